import os

import pytest
import torch
from torch.utils.data import DataLoader

from clap_core.data.collect import CollectConfig, collect
from clap_core.data.dataset import Dataset
from clap_core.data.object_positions import ObjectPositionDataset
from clap_core.data.trajectories import TrajectoryConfig, TrajectoryDataset, collate_trajectories
from clap_core.errors import ClapError
from clap_core.geometry import ViewGeometry

CONFIG = TrajectoryConfig(followups=1, geometry=ViewGeometry(resolution=48), draws_per_sample=2)


@pytest.fixture(scope="module")
def root(tmp_path_factory):
    root = tmp_path_factory.mktemp("cached")
    for kind in ({"episodes_per_variation": 1, "followup_observations": 1}, {"object_scenes": 1}):
        list(collect(root, CollectConfig(tasks=("push_button+0",), image_size=40, **kind))[1])
    assert len(Dataset(root).index()) == len(Dataset(root).index("object_scenes")) == 1
    return root


def assert_same_sample(a: dict, b: dict):
    assert a.keys() == b.keys()
    for key, value in a.items():
        if isinstance(value, torch.Tensor):
            assert value.dtype == b[key].dtype and torch.equal(value, b[key]), key
        elif key == "objects" or key == "object_pixels":
            assert all(torch.equal(value[n], b[key][n]) for n in value), key
        else:
            assert value == b[key], key


def test_cached_samples_equal_the_samples_built_on_the_fly_bit_for_bit(root, tmp_path):
    fresh, cached = TrajectoryDataset(root, CONFIG), TrajectoryDataset(root, CONFIG, cache=tmp_path)
    assert len(fresh) >= 4  # keyframes and one follow-up each
    for epoch in (0, 1, 2):  # epoch 2 reuses draw 0, read back from the cache
        fresh.set_epoch(epoch)
        cached.set_epoch(epoch)
        for i in range(len(fresh)):
            assert_same_sample(cached[i], fresh[i])
    assert len(list(cached.cache.folder.glob("*.npz"))) == 2 * len(cached)


def test_a_cached_sample_does_not_read_its_episode_again(root, tmp_path):
    filled = TrajectoryDataset(root, CONFIG, cache=tmp_path)
    expected = [filled[i] for i in range(len(filled))]
    reader = TrajectoryDataset(root, CONFIG, cache=tmp_path)
    episode = root / Dataset(root).index()[0]["file"]
    moved = episode.with_suffix(".away")
    os.replace(episode, moved)
    try:
        for i, sample in enumerate(expected):
            assert_same_sample(reader[i], sample)
    finally:
        os.replace(moved, episode)


def test_a_changed_config_or_dataset_uses_another_cache_folder(root, tmp_path):
    folder = TrajectoryDataset(root, CONFIG, cache=tmp_path).cache.folder
    assert TrajectoryDataset(root, CONFIG, cache=tmp_path).cache.folder == folder
    other_zoom = TrajectoryConfig(followups=1, geometry=CONFIG.geometry, draws_per_sample=2, zoom=2.0)
    assert TrajectoryDataset(root, other_zoom, cache=tmp_path).cache.folder != folder
    episode = root / Dataset(root).index()[0]["file"]
    stat = episode.stat()
    os.utime(episode, ns=(stat.st_atime_ns, stat.st_mtime_ns + 1))  # the episode was written again
    assert TrajectoryDataset(root, CONFIG, cache=tmp_path).cache.folder != folder


def test_an_unreadable_entry_is_rebuilt(root, tmp_path):
    ds = TrajectoryDataset(root, CONFIG, cache=tmp_path)
    expected = ds[0]
    entry = ds.cache.path(0, 0)
    entry.write_bytes(entry.read_bytes()[:100])  # truncated
    assert_same_sample(ds[0], expected)
    assert ds.cache.load(0, 0) is not None


def test_random_draws_need_a_fixed_pool_to_be_cached(root, tmp_path):
    with pytest.raises(ClapError, match="draws_per_sample"):
        TrajectoryDataset(root, TrajectoryConfig(geometry=CONFIG.geometry), cache=tmp_path)
    # without noise or augmentation every epoch has the same single draw
    fixed = TrajectoryConfig(followups=1, geometry=CONFIG.geometry, augment=None, centre_noise=0.0)
    ds = TrajectoryDataset(root, fixed, cache=tmp_path)
    first = ds[0]
    ds.set_epoch(5)
    assert_same_sample(ds[0], first)
    assert len(list(ds.cache.folder.glob("*.npz"))) == 1
    with pytest.raises(ValueError, match="draws_per_sample"):
        TrajectoryConfig(draws_per_sample=0)


def test_dataloader_workers_fill_one_cache(root, tmp_path):
    ds = TrajectoryDataset(root, CONFIG, cache=tmp_path)
    loader = DataLoader(ds, batch_size=2, num_workers=2, collate_fn=collate_trajectories)
    batches = list(loader)
    assert len(list(ds.cache.folder.glob("*.npz"))) == len(ds)
    again = list(DataLoader(ds, batch_size=2, collate_fn=collate_trajectories))
    assert all(torch.equal(a["zoom_xyz"], b["zoom_xyz"]) for a, b in zip(batches, again))


def test_object_position_samples_are_cached_exactly(root, tmp_path):
    geometry = ViewGeometry(resolution=48)
    fresh = ObjectPositionDataset(root, geometry)[0]
    cached = ObjectPositionDataset(root, geometry, cache=tmp_path)
    for _ in range(2):  # written, then read
        assert_same_sample(cached[0], fresh)
