import numpy as np
import pytest
import torch
from torch.utils.data import DataLoader

from clap_core.data.collect import CollectConfig, collect
from clap_core.data.dataset import Dataset
from clap_core.data.trajectories import INITIAL_STEP, TrajectoryConfig, TrajectoryDataset, collate_trajectories
from clap_core.data.episode import read_observation
from clap_core.geometry import ViewGeometry, fuse, random_transform, render_views

GEOMETRY = ViewGeometry(resolution=64)


@pytest.fixture(scope="module")
def root(tmp_path_factory):
    root = tmp_path_factory.mktemp("traj")
    list(collect(root, CollectConfig(tasks=("pick_and_lift+0",), episodes_per_variation=1, image_size=48,
                                     followup_observations=2))[1])
    return root


def test_one_sample_per_kept_observation_paired_with_the_next_keyframe(root):
    episode = next(Dataset(root).episodes())
    everything = TrajectoryDataset(root, TrajectoryConfig(geometry=GEOMETRY))
    keyframes_only = TrajectoryDataset(root, TrajectoryConfig(followups=0, geometry=GEOMETRY))
    assert len(everything) == len(episode.obs_action)
    assert len(keyframes_only) == len(episode.keyframes)
    for i, kf in enumerate(episode.keyframes):
        sample = keyframes_only[i]
        assert sample["step"] == kf.step and sample["is_keyframe"]
        assert sample["previous_step"] == (INITIAL_STEP if i == 0 else episode.keyframes[i - 1].step)
        assert sample["subtask_plan"] == episode.plan[kf.subtask]
        assert sample["instruction"] == episode.instruction


def test_without_noise_or_augmentation_the_keypoint_is_the_zoomed_views_centre(root):
    ds = TrajectoryDataset(root, TrajectoryConfig(followups=0, augment=None, centre_noise=0.0, geometry=GEOMETRY))
    episode = next(Dataset(root).episodes())
    for i, kf in enumerate(episode.keyframes):
        sample = ds[i]
        np.testing.assert_allclose(sample["keypoint"].numpy(), kf.action.position, atol=1e-6)
        centre_pixel = (GEOMETRY.resolution - 1) / 2
        np.testing.assert_allclose(sample["zoom_keypoint_pixels"].numpy(), centre_pixel, atol=0.5)
        assert sample["views_rgb"].shape == (3, 3, 64, 64) and sample["zoom_mask"].shape == (3, 64, 64)
        assert sample["views_mask"].float().mean() > 0.05  # the table and objects are drawn


def test_zoom_centre_noise_is_bounded_and_keypoint_follows_the_zoom(root):
    ds = TrajectoryDataset(root, TrajectoryConfig(augment=None, centre_noise=0.05, geometry=GEOMETRY))
    for i in range(len(ds)):
        s = ds[i]
        offset = s["zoom_centre"] - s["keypoint"]
        assert offset.abs().max() <= 0.05 + 1e-6
        pivot = torch.as_tensor(GEOMETRY.centre, dtype=torch.float32)
        torch.testing.assert_close(s["zoom_keypoint"], pivot + 4 * (s["keypoint"] - s["zoom_centre"]))


def test_augmentation_moves_keypoint_and_objects_together(root):
    plain = TrajectoryDataset(root, TrajectoryConfig(followups=0, augment=None, centre_noise=0.0, geometry=GEOMETRY))
    moved = TrajectoryDataset(root, TrajectoryConfig(followups=0, centre_noise=0.0, geometry=GEOMETRY))
    for i in range(len(plain)):
        a, b = plain[i], moved[i]
        for name in a["objects"]:
            da = torch.linalg.norm(a["objects"][name] - a["keypoint"])
            db = torch.linalg.norm(b["objects"][name] - b["keypoint"])
            assert abs(float(da - db)) < 1e-4
    assert any(not torch.allclose(plain[i]["keypoint"], moved[i]["keypoint"]) for i in range(len(plain)))


def test_draws_are_deterministic_per_seed_epoch_and_index(root):
    a = TrajectoryDataset(root, TrajectoryConfig(seed=3, geometry=GEOMETRY))
    b = TrajectoryDataset(root, TrajectoryConfig(seed=3, geometry=GEOMETRY))
    torch.testing.assert_close(a[2]["zoom_rgb"], b[2]["zoom_rgb"])
    torch.testing.assert_close(a[2]["action"], b[2]["action"])
    b.set_epoch(1)
    assert not torch.equal(a[2]["zoom_centre"], b[2]["zoom_centre"])


def test_several_draws_per_epoch_give_every_observation_that_many_augmented_copies(root):
    once = TrajectoryDataset(root, TrajectoryConfig(seed=3, geometry=GEOMETRY, zoom_views=False))
    thrice = TrajectoryDataset(root, TrajectoryConfig(seed=3, geometry=GEOMETRY, zoom_views=False, draws_per_epoch=3))
    n = len(once)
    assert len(thrice) == 3 * n
    copies = [thrice[2 + k * n] for k in range(3)]
    assert {c["step"] for c in copies} == {once[2]["step"]}
    torch.testing.assert_close(copies[0]["action"], once[2]["action"])  # copy 0 of epoch 0 is the single draw
    actions = torch.stack([c["action"] for c in copies])
    assert len({tuple(a.tolist()) for a in actions}) == 3  # each copy its own augmentation
    thrice.set_epoch(1)
    assert not any(torch.equal(thrice[2]["action"], a) for a in actions)  # the next epoch draws anew
    with pytest.raises(ValueError, match="pool of at least as many"):
        TrajectoryConfig(draws_per_epoch=3, draws_per_sample=2)
    with pytest.raises(ValueError, match="identical samples"):
        TrajectoryConfig(draws_per_epoch=2, augment=None, centre_noise=0.0)


def test_collate_batches_tensors_and_keeps_text(root):
    ds = TrajectoryDataset(root, TrajectoryConfig(geometry=GEOMETRY))
    batch = next(iter(DataLoader(ds, batch_size=3, collate_fn=collate_trajectories)))
    assert batch["zoom_rgb"].shape == (3, 3, 3, 64, 64) and batch["action"].shape == (3, 9)
    assert len(batch["step"]) == 3 and isinstance(batch["objects"][0], dict)


def test_dataset_pickles_for_spawned_dataloader_workers(root):
    """Spawned workers (macOS, Windows) receive the dataset pickled."""
    import pickle

    ds = TrajectoryDataset(root, TrajectoryConfig(geometry=GEOMETRY))
    clone = pickle.loads(pickle.dumps(ds))
    torch.testing.assert_close(clone[1]["zoom_rgb"], ds[1]["zoom_rgb"])


def test_without_zoomed_views_and_filtered_by_file(root):
    full = TrajectoryDataset(root, TrajectoryConfig(geometry=GEOMETRY))
    scene_only = TrajectoryDataset(root, TrajectoryConfig(geometry=GEOMETRY, zoom_views=False),
                                   files=[r["file"] for r in Dataset(root).index()])
    a, b = full[1], scene_only[1]
    assert not {"zoom_rgb", "zoom_xyz", "zoom_depth", "zoom_mask"} & set(b) and "zoom_rgb" in a
    torch.testing.assert_close(a["views_rgb"], b["views_rgb"])
    torch.testing.assert_close(a["keypoint_pixels"], b["keypoint_pixels"])
    assert len(TrajectoryDataset(root, TrajectoryConfig(geometry=GEOMETRY), files=[])) == 0


def test_augmentation_moves_the_whole_cloud_then_crops_it(root):
    """As RVT-2: scene outside the box that the motion brings in fills the views, where cropping before the
    motion leaves empty wedges at the rotated box's corners."""
    config = TrajectoryConfig(followups=0, centre_noise=0.0, geometry=GEOMETRY)
    ds = TrajectoryDataset(root, config)
    gains = []
    for index in range(len(ds)):
        ref = ds.refs[index]
        transform = random_transform(np.random.default_rng([config.seed, 0, index]), config.augment,
                                     ds.episodes[ref.file].keyframes[ref.action].action)
        obs = read_observation(root / ref.file, ref.observation)
        cropped_first = fuse(obs["rgb"], obs["depth"], obs["intrinsics"], obs["extrinsics"], GEOMETRY.bounds)
        wedged = render_views(transform.apply(cropped_first.points), cropped_first.colors, GEOMETRY)
        top = ds[index]["views_mask"][0]
        assert bool((top | ~wedged.mask[0]).all())  # everything the crop-first views show is drawn
        gains.append(float(top.float().mean() - wedged.mask[0].float().mean()))
    assert max(gains) > 0.02  # and more: at least one draw turned the box enough to open wedges
