import dataclasses

import numpy as np
import pybullet as pb
import pytest

from clap_core.sim.assets import load_urdf
from clap_core.sim.assets.objects import block_urdf
from clap_core.sim.cameras import (CAMERA_NAMES, STATIC_CAMERAS, CameraConfig, Cameras, fused_point_cloud,
                                   intrinsics_matrix, unproject)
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


def _tilted_box(world: World) -> int:
    """A box turned about all three axes, so that its faces' depth changes across every pixel row and
    column: a sampling point off by a fraction of a pixel moves the unprojected points off the faces."""
    c, half = world.client, [0.08, 0.06, 0.04]
    return pb.createMultiBody(0, pb.createCollisionShape(pb.GEOM_BOX, halfExtents=half, physicsClientId=c),
                              pb.createVisualShape(pb.GEOM_BOX, halfExtents=half, physicsClientId=c),
                              [0.3, -0.05, TABLE_HEIGHT + 0.15], pb.getQuaternionFromEuler([0.35, -0.5, 0.7]),
                              physicsClientId=c)


def _raycast_errors(world: World, frame, body: int, intrinsics: np.ndarray | None = None) -> np.ndarray:
    """For each pixel of `body`: the distance between its unprojected point and where the ray from the camera
    through that point first meets the body's collision box (p.rayTestBatch), in metres."""
    if intrinsics is not None:
        frame = dataclasses.replace(frame, intrinsics=intrinsics)
    points, _ = unproject(frame)
    valid = frame.depth.reshape(-1) < 3.99
    on_body = points[(frame.object_id.reshape(-1) == body)[valid]]
    eye = frame.extrinsics[:3, 3]
    ends = eye + (on_body - eye) * 1.5
    hits = pb.rayTestBatch([tuple(eye)] * len(ends), ends.tolist(), physicsClientId=world.client)
    hit_body = np.array([h[0] for h in hits])
    hit_points = np.array([h[3] for h in hits])
    assert np.mean(hit_body == body) > 0.95
    return np.linalg.norm(hit_points - on_body, axis=1)[hit_body == body]


def test_unprojected_pixels_meet_the_ray_cast_surface():
    """The intrinsics carry the CPU renderer's sampling point (j, i + 1): the points lie on the box to
    micrometres, and the pixel-centre convention is measurably off."""
    world = World()
    box = _tilted_box(world)
    robot = Panda(world)
    frames = Cameras(world, robot.id, CameraConfig(image_size=128, names=("front", "left_shoulder"))).render_all()
    for name, frame in frames.items():
        errors = _raycast_errors(world, frame, box)
        assert len(errors) > 200 and np.median(errors) < 2e-5, name  # 0.02 mm
        centre_k = intrinsics_matrix(128, STATIC_CAMERAS[name].fov_deg, "egl")  # samples at the pixel centre
        assert np.median(_raycast_errors(world, frame, box, centre_k)) > 10 * np.median(errors), name
    world.close()


def test_table_points_lie_at_table_height():
    world = World()
    robot = Panda(world)
    frames = Cameras(world, robot.id, CameraConfig(image_size=96)).render_all()
    table = world.bodies["table"]
    for name in ("front", "left_shoulder", "right_shoulder"):
        frame = frames[name]
        points, _ = unproject(frame)
        on_table = points[(frame.object_id.reshape(-1) == table)[frame.depth.reshape(-1) < 3.99]]
        assert len(on_table) > 1000
        assert np.median(np.abs(on_table[:, 2] - TABLE_HEIGHT)) < 2e-5, name
    world.close()


def test_egl_renderer_samples_pixel_centres(egl):
    """Where PyBullet's EGL plugin loads (Mesa's llvmpipe here), it draws the cameras' images and samples
    pixel centres: the intrinsics follow, and the points meet the box to its 16-bit depth buffer's
    precision."""
    world = World(renderer="egl")
    box = _tilted_box(world)
    robot = Panda(world)
    frame = Cameras(world, robot.id, CameraConfig(image_size=128, names=("front",))).render("front")
    assert len(np.unique(frame.depth[frame.object_id == box])) < 0.6 * (frame.object_id == box).sum()  # coarse
    errors = _raycast_errors(world, frame, box)
    tiny_k = intrinsics_matrix(128, STATIC_CAMERAS["front"].fov_deg, "tiny")
    assert np.median(errors) < 5e-4 and np.median(_raycast_errors(world, frame, box, tiny_k)) > 2 * np.median(errors)
    world.close()


def test_an_egl_observation_is_close_to_the_tiny_one(egl):
    """Both renderers on the same scene at 64 px (measured here: bodies 97.7-99.6% pixel for pixel, colours
    22-25 levels apart on average, as EGL lights and shades otherwise, the cube's mean colour within 15 levels,
    EGL's table points 0.35 mm from its height, its 16-bit depth buffer's step; bench/results/render.md)."""
    frames = {}
    for renderer in ("egl", "tiny"):
        world = World(renderer=renderer)
        robot = Panda(world)
        cube = world.add("cube", load_urdf(world, block_urdf((0.06, 0.06, 0.06), (1, 0, 0, 1)),
                                           (0.3, 0.1, TABLE_HEIGHT + 0.03)))
        world.settle()
        frames[renderer] = Cameras(world, robot.id, CameraConfig(image_size=64)).render_all()
        table = world.bodies["table"]
        world.close()
    for name in CAMERA_NAMES:
        tiny, egl = frames["tiny"][name], frames["egl"][name]
        assert np.mean(tiny.object_id == egl.object_id) > 0.97, name
        assert np.abs(tiny.rgb.astype(int) - egl.rgb).mean() < 32, name
        if (tiny.object_id == cube).any():
            assert np.abs(tiny.rgb[tiny.object_id == cube].mean(0) - egl.rgb[egl.object_id == cube].mean(0)).max() < 30
        points, _ = unproject(egl)
        on_table = points[(egl.object_id.reshape(-1) == table)[egl.depth.reshape(-1) < 3.99]]
        assert len(on_table) > 500 and np.median(np.abs(on_table[:, 2] - TABLE_HEIGHT)) < 1e-3, name
