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
