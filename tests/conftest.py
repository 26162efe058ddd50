"""Shared fixtures. The README's `pytest` runs the suite on pytest-xdist workers (pyproject's addopts); each
worker takes its share of the cores for torch and OpenMP, so two workers on two cores do not each spin two."""

import os

if "PYTEST_XDIST_WORKER_COUNT" in os.environ:  # set before torch is imported; child processes inherit it
    os.environ["OMP_NUM_THREADS"] = str(max(1, (os.cpu_count() or 1) // int(os.environ["PYTEST_XDIST_WORKER_COUNT"])))

import pytest  # noqa: E402

from clap_core.data.collect import CollectConfig, collect  # noqa: E402
from clap_core.sim.cameras import CameraConfig  # noqa: E402
from clap_core.tasks.env import EnvConfig  # noqa: E402

TWO_TASKS = ("push_button+0", "open_drawer+0")


@pytest.fixture
def small_env_config():
    """Small images: PyBullet's CPU renderer costs about 65 ms per 256x256 image."""
    return EnvConfig(cameras=CameraConfig(image_size=48))


@pytest.fixture(scope="session")
def two_task_dataset(tmp_path_factory):
    """The dataset the planner, actor and end-to-end tests train on (read only): two episodes of each of
    two variations (64 px cameras, 2 follow-ups per keyframe) and two object scenes of each."""
    root = tmp_path_factory.mktemp("two-task-data")
    list(collect(root, CollectConfig(tasks=TWO_TASKS, episodes_per_variation=2, image_size=64, followup_observations=2))[1])
    list(collect(root, CollectConfig(tasks=TWO_TASKS, object_scenes=2, image_size=64))[1])
    return root


def _untrained_run(folder, kind: str, model, job: dict, save=None):
    """A run folder as the training commands write it, of a model that has not trained (weights as initialised)."""
    import json

    (save or model.save_pretrained)(folder / "model")
    (folder / "config.json").write_text(json.dumps({"kind": kind, "job": job, "optim": {}}))
    return folder


@pytest.fixture(scope="session")
def untrained_runs(tmp_path_factory):
    """Run folders of tiny untrained models, in seconds: "rvt2" (the baseline) and CLAP's "planner" (56 px views,
    pointer head) and "actor": for the paths that load and serve models, where what they predict is noise."""
    import dataclasses

    import torch

    from clap_core.actor import RVT2, Actor, ActorConfig
    from clap_core.config import config_dict
    from clap_core.planner import PlannerConfig
    from clap_core.planner.model import build_tiny, save_planner, tiny_processor

    root = tmp_path_factory.mktemp("untrained-runs")
    actor = ActorConfig(view_size=64, patch_size=16, channels=16, width=32, heads=2, within_layers=1, joint_layers=1,
                        text_length=48)
    rvt2 = dataclasses.replace(actor, encoders="scratch", baseline="rvt2")
    planner = PlannerConfig(model="tiny", image_size=56, pointer_head=True, max_new_tokens=64)
    torch.manual_seed(0)
    runs = {"rvt2": ("rvt2", RVT2(rvt2), {"baseline": "rvt2", "actor": config_dict(rvt2)}, None),
            "actor": ("actor", Actor(actor), {"actor": config_dict(actor)}, None)}
    processor = tiny_processor(planner.image_size)
    model = build_tiny(processor, seed=0, image_size=planner.image_size, pointer=True)
    runs["planner"] = ("planner", model, {"planner": config_dict(planner)},
                       lambda folder: save_planner(model, processor, folder))
    for name, (kind, built, job, save) in runs.items():
        folder = root / name
        folder.mkdir()
        _untrained_run(folder, kind, built, job, save)
    return root
