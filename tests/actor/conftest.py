import dataclasses

import pytest

from clap_core.actor import ActorConfig
from clap_core.training import OptimConfig

# 64 px views, a 4x4 token grid and a 1 + 1 layer transformer: every stage runs, in milliseconds
TINY = ActorConfig(view_size=64, patch_size=16, channels=16, width=32, heads=2, within_layers=1, joint_layers=1,
                   text_length=48, val_fraction=0.25,
                   optim=OptimConfig(lr=1e-3, batch_size=2, steps=4, epochs=None, log_every=1, save_every=2))


@pytest.fixture(scope="session")
def episodes(two_task_dataset):
    """Two tasks, two episodes each (one held out for validation by val_fraction 0.25)."""
    return two_task_dataset


@pytest.fixture
def tiny():
    return TINY


def rvt2(config: ActorConfig) -> ActorConfig:
    return dataclasses.replace(config, encoders="scratch", baseline="rvt2")
