import numpy as np
import pytest

from clap_core.sim.assets import load_urdf
from clap_core.sim.assets.objects import block_urdf
from clap_core.sim.cameras import CAMERA_NAMES, CameraConfig, Cameras, fused_point_cloud, unproject
from clap_core.sim.robot import Panda
from clap_core.sim.world import TABLE_HEIGHT, World


@pytest.fixture(scope="module")
def scene():
    world = World()
    robot = Panda(world)
    cube = world.add("cube", load_urdf(world, block_urdf((0.06, 0.06, 0.06), (1, 0, 0, 1)), (0.3, 0.1, TABLE_HEIGHT + 0.03)))
    world.settle()
    cams = Cameras(world, robot.id, CameraConfig(image_size=96))
    yield world, robot, cube, cams.render_all()
    world.close()


def test_every_camera_renders_rgbd_and_segmentation(scene):
    _, _, _, frames = scene
    assert set(frames) == set(CAMERA_NAMES)
    for f in frames.values():
        assert f.rgb.shape == (96, 96, 3) and f.rgb.dtype == np.uint8
        assert f.depth.shape == (96, 96) and f.depth.dtype == np.float32
        assert f.object_id.shape == f.link_id.shape == (96, 96)


def test_cube_pixels_unproject_onto_the_cube(scene):
    """Metric depth + intrinsics + extrinsics put each of the cube's pixels on the cube's surface."""
    world, _, cube, frames = scene
    lo, hi = world.aabb(cube)
    for name, f in frames.items():
        points, _ = unproject(f)
        valid = f.depth.reshape(-1) < 3.99
        on_cube = points[(f.object_id.reshape(-1) == cube)[valid]]
        assert len(on_cube) > 5, name
        assert np.all(on_cube > lo - 0.004) and np.all(on_cube < hi + 0.004), name


def test_segmentation_keeps_robot_link_ids(scene):
    _, robot, _, frames = scene
    links = np.unique(frames["front"].link_id[frames["front"].object_id == robot.id])
    assert len(links) > 3  # several distinct Panda links are told apart


def test_fused_cloud_contains_table_surface(scene):
    _, _, _, frames = scene
    points, colours = fused_point_cloud(frames)
    assert points.shape[1] == 3 and colours.shape == points.shape
    near_table = np.abs(points[:, 2] - TABLE_HEIGHT) < 0.003
    assert near_table.mean() > 0.2
