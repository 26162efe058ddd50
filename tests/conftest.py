import pytest

from clap_core.sim.cameras import CameraConfig
from clap_core.tasks.env import EnvConfig


@pytest.fixture
def small_env_config():
    """Small images: PyBullet's CPU renderer costs about 65 ms per 256x256 image."""
    return EnvConfig(cameras=CameraConfig(image_size=48))
