import dataclasses
import importlib.util

import numpy as np
import pybullet as pb
import pytest

from clap_core.sim.assets import load_urdf
from clap_core.sim.assets.objects import block_urdf
from clap_core.sim.cameras import (CAMERA_NAMES, FAR, NEAR, STATIC_CAMERAS, CameraConfig, CameraFrame, Cameras,
                                   _look_at, fused_point_cloud, intrinsics_matrix, unproject)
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


def test_egl_renderer_samples_pixel_centres():
    """Where PyBullet's EGL plugin loads (Mesa's llvmpipe here), its frames unproject onto the box with the
    pixel-centre convention, SAMPLE_OFFSETS["egl"]; its 16-bit depth buffer makes them coarser than the CPU
    renderer's."""
    world = World()
    plugin = importlib.util.find_spec("eglRenderer")
    # loaded before the box exists: the plugin renders only bodies created after it
    if plugin is None or pb.loadPlugin(plugin.origin, "_eglRendererPlugin", physicsClientId=world.client) < 0:
        world.close()
        pytest.skip("PyBullet's EGL plugin does not load here")
    box = _tilted_box(world)
    size, spec = 128, STATIC_CAMERAS["front"]
    pose = _look_at(spec.eye, spec.target, spec.up)
    eye = pose[:3, 3]
    view = pb.computeViewMatrix(eye, eye + pose[:3, 2], -pose[:3, 1], physicsClientId=world.client)
    proj = pb.computeProjectionMatrixFOV(spec.fov_deg, 1.0, NEAR, FAR, physicsClientId=world.client)
    _, _, _, zbuf, seg = pb.getCameraImage(size, size, view, proj, renderer=pb.ER_BULLET_HARDWARE_OPENGL,
                                           physicsClientId=world.client)
    zbuf = np.asarray(zbuf, dtype=np.float64).reshape(size, size)
    depth = (FAR * NEAR / (FAR - (FAR - NEAR) * zbuf)).astype(np.float32)
    object_id = np.asarray(seg).reshape(size, size)
    frame = CameraFrame(np.zeros((size, size, 3), np.uint8), depth, object_id, object_id * 0,
                        intrinsics_matrix(size, spec.fov_deg, "egl"), pose)
    errors = _raycast_errors(world, frame, box)
    tiny_k = intrinsics_matrix(size, spec.fov_deg, "tiny")
    assert np.median(errors) < 5e-4 and np.median(_raycast_errors(world, frame, box, tiny_k)) > 2 * np.median(errors)
    world.close()
