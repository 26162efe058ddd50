import json

import numpy as np
import pytest
import torch

from clap_core.actor import Actor, RVT2
from clap_core.actor.heads import ConvexUpSampler, heatmap_loss, heatmap_targets
from clap_core.actor.training import ActorJob
from clap_core.data.episode import read_observation
from clap_core.data.trajectories import TrajectoryDataset
from clap_core.geometry import CropZoom, fuse_observation, lift_heatmaps, project
from clap_core.sim.action import Action

from .conftest import rvt2


def first_batch(job, size=2):
    return job.collate([job.train_dataset()[i] for i in range(size)])


def test_shapes_through_every_stage(episodes, tiny):
    job = ActorJob(tiny, episodes)
    batch = first_batch(job)
    model = job.build_model()
    r, g = tiny.view_size, tiny.grid
    assert batch["zoom_rgb"].shape == (2, 3, 3, r, r) and batch["zoom_proprio"].shape == (2, 8)
    stage = model.fine
    tokens = stage.encoder(batch["zoom_rgb"], batch["zoom_depth"], batch["zoom_xyz"], batch["zoom_mask"])
    assert tokens.shape == (2, 3, g, g, tiny.channels)
    text = model.text(batch["text"])
    assert text.shape == (2, tiny.text_length, 64)
    features = stage.mvt(tokens, batch["zoom_proprio"], text)
    assert features.shape == (2, 3, 2 * tiny.channels, g, g)
    output = model(batch)
    assert output.heatmaps.shape == (2, 3, r, r)
    assert output.rotation.shape == (2, 3, 72) and output.gripper.shape == (2, 2) and output.collision.shape == (2, 2)
    loss, parts = job.loss(model, batch)
    assert torch.isfinite(loss) and set(parts) == {"translation", "rotation_x", "rotation_y", "rotation_z",
                                                    "gripper", "collision"}
    loss.backward()
    assert all(p.grad is not None for p in job.trainable_parameters(model))


def test_rvt2_coarse_and_fine_stages(episodes, tiny):
    job = ActorJob(rvt2(tiny), episodes)
    batch = first_batch(job)
    model = job.build_model()
    output = model(batch)
    assert output["coarse"].heatmaps.shape == (2, 3, tiny.view_size, tiny.view_size) and output["coarse"].rotation is None
    assert output["fine"].rotation.shape == (2, 3, 72)
    loss, parts = job.loss(model, batch)
    assert "coarse_translation" in parts and torch.isfinite(loss)


def test_rvt2_reads_the_task_description_and_clap_the_step(episodes, tiny):
    step = ActorJob(tiny, episodes).train_dataset()[0]["text"]
    sample = TrajectoryDataset(episodes)[0]
    assert step == sample["step"] and ActorJob(rvt2(tiny), episodes).train_dataset()[0]["text"] == sample["instruction"]


def test_convex_upsampler_and_heatmap_targets():
    up = ConvexUpSampler(channels=8, ratio=16)
    assert up(torch.randn(2, 8, 4, 4)).shape == (2, 1, 64, 64)
    pixels = torch.tensor([[[10.0, 20.0], [30.4, 5.6], [-50.0, 3.0]]])
    targets = heatmap_targets(pixels, 64, sigma=1.5)
    assert targets[0, :2].sum(dim=(-2, -1)).allclose(torch.ones(2)) and targets[0, 2].sum() == 0  # off the image
    assert targets[0, 0].argmax().item() == 20 * 64 + 10 and targets[0, 1].argmax().item() == 6 * 64 + 30
    disc = sum(1 for i in range(-5, 6) for j in range(-5, 6) if i * i + j * j <= 4.5 ** 2)  # radius 3 sigma
    assert (targets[0, 0] > 0).sum() == disc
    perfect = torch.log(targets.clamp(min=1e-30))
    assert heatmap_loss(perfect, targets) < heatmap_loss(torch.zeros_like(perfect), targets)


def test_a_known_target_is_the_heatmap_argmax_after_a_short_overfit(episodes, tiny):
    torch.manual_seed(0)
    job = ActorJob(tiny, episodes)
    batch = first_batch(job, size=1)
    model = job.build_model()
    optimizer = torch.optim.AdamW(job.trainable_parameters(model), lr=3e-3)
    for _ in range(60):
        loss, _ = job.loss(model, batch)
        optimizer.zero_grad()
        loss.backward()
        optimizer.step()
    model.eval()
    with torch.no_grad():
        output = model(batch)
    target = batch["zoom_target_pixels"][0]  # (V, 2) u, v
    r = tiny.view_size
    argmax = output.heatmaps[0].flatten(-2).argmax(-1)
    found = torch.stack([argmax % r, argmax // r], dim=-1).float()
    assert (found - target).abs().max() <= 1.0
    # and the lifted 3D point is the keypoint, to about a zoomed pixel (1 m / 64 px / zoom 4 = 4 mm)
    point, _ = lift_heatmaps(output.heatmaps, tiny.geometry)
    world = CropZoom.around(batch["zoom_centre"][0], tiny.geometry, tiny.zoom).invert(point[0])
    assert (world - batch["action"][0, :3]).norm() < 0.01
    assert output.rotation[0].argmax(-1).tolist() == batch["rotation_bins"][0].tolist()


@pytest.mark.parametrize("baseline", [None, "rvt2"])
def test_save_and_load_give_identical_outputs_and_predictions(episodes, tiny, tmp_path, baseline):
    config = rvt2(tiny) if baseline else tiny
    job = ActorJob(config, episodes)
    batch = first_batch(job)
    model = job.build_model().eval()
    job.save_model(model, tmp_path / "model")
    assert {p.name for p in (tmp_path / "model").iterdir()} >= {"config.json", "model.safetensors"}
    saved = json.loads((tmp_path / "model" / "config.json").read_text())  # a type the hub and readers recognise
    assert (saved["model_type"], saved["architectures"]) == (("clap_rvt2", ["RVT2"]) if baseline else ("clap_actor", ["Actor"]))
    loaded = job.load_model(tmp_path / "model")
    assert type(loaded) is (RVT2 if baseline else Actor)
    with torch.no_grad():
        a, b = model(batch), loaded(batch)
    a, b = (a["fine"], b["fine"]) if baseline else (a, b)
    assert torch.equal(a.heatmaps, b.heatmaps) and torch.equal(a.rotation, b.rotation)

    dataset = TrajectoryDataset(episodes)
    ref = dataset.refs[0]
    observation = read_observation(dataset.dataset.root / ref.file, ref.observation)
    cloud = fuse_observation(observation)
    keyframe = dataset.episodes[ref.file].keyframes[ref.action]
    centre = np.asarray(keyframe.action.position) + 0.02
    args = (cloud.points, cloud.colors) + ((centre,) if baseline is None else ()) + (
        keyframe.step, observation["gripper_pose"], bool(observation["gripper_open"]))
    first, second = model.predict(*args), loaded.predict(*args)
    assert isinstance(first.action, Action) and first.action == second.action
    assert first.heatmaps.shape == (3, tiny.view_size, tiny.view_size)
    assert first.heatmaps.sum(dim=(-2, -1)).allclose(torch.ones(3))
    # the action lies in the zoomed box around the centre it was read from
    inside = first.crop.apply(torch.tensor(first.action.position, dtype=torch.float64))
    assert project(inside, tiny.geometry)[1]
    if baseline:
        assert first.coarse_heatmaps.shape == (3, tiny.view_size, tiny.view_size)
    else:
        assert np.allclose(first.crop.centre, centre)


def test_saving_and_loading_the_actor_warns_of_nothing(tiny, tmp_path):
    """A normal run prints no library warnings (transformers' checks once warned of SigLIP's class defaults)."""
    import logging

    logging.Logger.warning_once.cache_clear()  # transformers warns once per process: another test may have
    warned = []
    handler = logging.Handler(logging.WARNING)
    handler.emit = warned.append
    logger = logging.getLogger("transformers")
    logger.addHandler(handler)
    try:
        Actor(tiny).save_pretrained(tmp_path / "model")
        Actor.from_pretrained(tmp_path / "model")
    finally:
        logger.removeHandler(handler)
    assert [r.getMessage() for r in warned] == []
