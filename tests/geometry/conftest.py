import numpy as np
import pytest

from clap_core.sim.assets import load_urdf
from clap_core.sim.assets.objects import block_urdf
from clap_core.sim.cameras import CameraConfig, Cameras
from clap_core.sim.world import TABLE_HEIGHT, World

CUBE_SIZE = 0.10
CUBE_CENTRE = (0.30, 0.10, TABLE_HEIGHT + CUBE_SIZE / 2)


@pytest.fixture(scope="session")
def cube_scene():
    """A 10 cm cube on the table seen by the three static cameras (no robot): frames, the cube's id and
    its box's lower and upper corners."""
    world = World()
    cube = world.add("cube", load_urdf(world, block_urdf((CUBE_SIZE,) * 3, (0.1, 0.3, 0.9, 1)), CUBE_CENTRE))
    world.settle()
    cameras = Cameras(world, robot_id=-1, config=CameraConfig(128, names=("front", "left_shoulder", "right_shoulder")))
    frames = cameras.render_all()
    centre = np.asarray(world.pose(cube)[0])  # where it settled
    world.close()
    return frames, cube, centre - CUBE_SIZE / 2, centre + CUBE_SIZE / 2
