"""RGB-D cameras as GemBench: front, left_shoulder, right_shoulder and wrist.

Depth is metric (from the OpenGL z-buffer), segmentation keeps both the object id and the link id,
and every camera exposes its intrinsics (pinhole K) and extrinsics (camera-to-world, OpenCV axes:
x right, y down, z forward), so that pixels unproject to world points.

Pixel convention of the stored intrinsics: pixel (column j, row i) covers [j, j+1) x [i, i+1) and its
value is the scene seen through (j + 0.5, i + 0.5), so `K^-1 [j + 0.5, i + 0.5, 1]` is the pixel's ray.
The renderers do not all sample there: PyBullet's CPU renderer (ER_TINY_RENDERER) rasterises at integer
coordinates of an image it then flips upside down, so its pixel (j, i) shows the ideal pinhole's point
(j, i + 1). Measured by casting rays (p.rayTestBatch) through the unprojected points of a tilted box, 256 px
front and shoulder cameras: median distance to the ray's hit 0.004-0.005 mm with (j, i + 1), 0.27-0.83 mm
with the pixel centre; the table's points lie 0.003 mm from its height instead of 1.1-1.2 mm. The intrinsics absorb each renderer's sampling point into the principal point, so every
consumer of the frames (fusion, unprojection) stays renderer-agnostic.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
import pybullet as pb

from .robot import HAND_LINK
from .world import World

CAMERA_NAMES = ("front", "left_shoulder", "right_shoulder", "wrist")
IMAGE_SIZES = range(16, 1025)  # px a side a dataset's or an evaluation's cameras may have
NEAR, FAR = 0.01, 4.0

# Where each renderer samples pixel (j, i), as (j, i) + offset in the ideal pinhole image (principal point
# at the image centre), keyed by `World.renderer`. "tiny" (ER_TINY_RENDERER, the default): measured, see
# the module docstring. "egl" (the EGL plugin, `World(renderer="egl")`, which then draws every image): the
# OpenGL pixel centre, measured only on Mesa's llvmpipe, whose 16-bit depth buffer limits the measurement
# to about +-0.15 px (and the points to about 0.3 mm); unverified on GPU drivers. tests/sim/test_cameras.py
# checks both.
SAMPLE_OFFSETS = {"tiny": (0.0, 1.0), "egl": (0.5, 0.5)}
# getCameraImage's renderer argument by `World.renderer` (a loaded EGL plugin draws whatever it says)
PYBULLET_RENDERERS = {"tiny": pb.ER_TINY_RENDERER, "egl": pb.ER_BULLET_HARDWARE_OPENGL}


@dataclass(frozen=True)
class CameraSpec:
    name: str
    eye: tuple[float, float, float] = (0.0, 0.0, 0.0)
    target: tuple[float, float, float] = (0.0, 0.0, 0.0)
    up: tuple[float, float, float] = (0.0, 0.0, 1.0)
    fov_deg: float = 40.0
    mounted_on_hand: bool = False


STATIC_CAMERAS = {
    "front": CameraSpec("front", eye=(1.10, 0.0, 1.55), target=(0.15, 0.0, 0.78)),
    "left_shoulder": CameraSpec("left_shoulder", eye=(-0.05, 0.60, 1.60), target=(0.35, -0.05, 0.80)),
    "right_shoulder": CameraSpec("right_shoulder", eye=(-0.05, -0.60, 1.60), target=(0.35, 0.05, 0.80)),
    "wrist": CameraSpec("wrist", fov_deg=60.0, mounted_on_hand=True),
    # Not an observation camera: the videos' default. From the robot's left, above the table's edge, it
    # sees the arm and the side of the objects that face the robot (drawer fronts, handles, doors), which
    # the front camera, facing the robot from behind the objects, does not.
    "overview": CameraSpec("overview", eye=(-0.10, 1.20, 1.80), target=(0.20, 0.0, 0.85), fov_deg=55.0),
}
VIDEO_CAMERA = "overview"


@dataclass(frozen=True)
class CameraConfig:
    image_size: int = 256
    names: tuple[str, ...] = CAMERA_NAMES


@dataclass
class CameraFrame:
    """One camera's picture: rgb (H,W,3) uint8, depth (H,W) float32 metres, object/link ids (H,W) int32
    (-1 where nothing), intrinsics (3,3), extrinsics camera-to-world (4,4)."""

    rgb: np.ndarray
    depth: np.ndarray
    object_id: np.ndarray
    link_id: np.ndarray
    intrinsics: np.ndarray
    extrinsics: np.ndarray
    extra: dict = field(default_factory=dict)


def _look_at(eye, target, up) -> np.ndarray:
    """Camera-to-world rotation+translation, OpenCV axes."""
    eye, target, up = (np.asarray(v, dtype=np.float64) for v in (eye, target, up))
    z = target - eye
    z /= np.linalg.norm(z)
    x = np.cross(z, up)
    if np.linalg.norm(x) < 1e-6:
        x = np.cross(z, (1.0, 0.0, 0.0))
    x /= np.linalg.norm(x)
    y = np.cross(z, x)
    pose = np.eye(4)
    pose[:3, 0], pose[:3, 1], pose[:3, 2], pose[:3, 3] = x, y, z, eye
    return pose


def intrinsics_matrix(size: int, fov_deg: float, renderer: str = "tiny") -> np.ndarray:
    """Pinhole K of a square image, in the module's pixel convention for `renderer`'s sampling point: a
    pixel sampled at (j, i) + offset of the ideal image has its ray through (j + 0.5, i + 0.5) of K."""
    f = size / (2.0 * np.tan(np.radians(fov_deg) / 2.0))
    du, dv = SAMPLE_OFFSETS[renderer]
    return np.array([[f, 0.0, size / 2.0 + 0.5 - du], [0.0, f, size / 2.0 + 0.5 - dv], [0.0, 0.0, 1.0]])


class Cameras:
    def __init__(self, world: World, robot_id: int, config: CameraConfig = CameraConfig()):
        unknown = set(config.names) - set(STATIC_CAMERAS)
        if unknown:
            raise ValueError(f"unknown cameras {sorted(unknown)}; known: {list(CAMERA_NAMES)}")
        self.world, self.robot_id, self.config = world, robot_id, config

    def extrinsics(self, name: str) -> np.ndarray:
        spec = STATIC_CAMERAS[name]
        if not spec.mounted_on_hand:
            return _look_at(spec.eye, spec.target, spec.up)
        # Wrist camera: on the hand, behind the fingers, looking along the approach axis (hand z).
        pos, quat = self.world.pose(self.robot_id, HAND_LINK)
        rot = np.array(pb.getMatrixFromQuaternion(quat)).reshape(3, 3)
        eye = np.asarray(pos) + rot @ np.array([0.06, 0.0, 0.02])
        target = eye + rot @ np.array([0.0, 0.0, 0.3])
        return _look_at(eye, target, rot @ np.array([-1.0, 0.0, 0.0]))

    def render(self, name: str) -> CameraFrame:
        self.world.check_drawable()
        size, spec = self.config.image_size, STATIC_CAMERAS[name]
        cam_to_world = self.extrinsics(name)
        eye, z_axis, y_axis = cam_to_world[:3, 3], cam_to_world[:3, 2], cam_to_world[:3, 1]
        view = pb.computeViewMatrix(eye, eye + z_axis, -y_axis, physicsClientId=self.world.client)
        proj = pb.computeProjectionMatrixFOV(spec.fov_deg, 1.0, NEAR, FAR, physicsClientId=self.world.client)
        _, _, rgba, zbuf, seg = pb.getCameraImage(
            size, size, view, proj, renderer=PYBULLET_RENDERERS[self.world.renderer],
            flags=pb.ER_SEGMENTATION_MASK_OBJECT_AND_LINKINDEX, physicsClientId=self.world.client,
        )
        rgba = np.asarray(rgba, dtype=np.uint8).reshape(size, size, 4)
        zbuf = np.asarray(zbuf, dtype=np.float64).reshape(size, size)
        depth = (FAR * NEAR / (FAR - (FAR - NEAR) * zbuf)).astype(np.float32)
        seg = np.asarray(seg, dtype=np.int64).reshape(size, size)
        background = seg < 0
        object_id = np.where(background, -1, seg & ((1 << 24) - 1)).astype(np.int32)
        link_id = np.where(background, -1, (seg >> 24) - 1).astype(np.int32)
        return CameraFrame(rgba[..., :3].copy(), depth, object_id, link_id, intrinsics_matrix(size, spec.fov_deg,
                                                                                    self.world.renderer), cam_to_world)

    def render_all(self) -> dict[str, CameraFrame]:
        return {name: self.render(name) for name in self.config.names}


def unproject(frame: CameraFrame, max_depth: float = FAR - 0.01) -> tuple[np.ndarray, np.ndarray]:
    """World-frame points (N,3) and their colours (N,3) for every pixel with valid depth (pixel rays through
    (j + 0.5, i + 0.5), the module's convention)."""
    h, w = frame.depth.shape
    v, u = np.mgrid[0:h, 0:w]
    k = frame.intrinsics
    z = frame.depth.astype(np.float64)
    x = (u + 0.5 - k[0, 2]) * z / k[0, 0]
    y = (v + 0.5 - k[1, 2]) * z / k[1, 1]
    cam = np.stack([x, y, z], axis=-1).reshape(-1, 3)
    world = cam @ frame.extrinsics[:3, :3].T + frame.extrinsics[:3, 3]
    valid = (z.reshape(-1) < max_depth)
    return world[valid], frame.rgb.reshape(-1, 3)[valid]


def fused_point_cloud(frames: dict[str, CameraFrame]) -> tuple[np.ndarray, np.ndarray]:
    """All cameras' points in the world frame, with colours."""
    parts = [unproject(f) for f in frames.values()]
    return np.concatenate([p[0] for p in parts]), np.concatenate([p[1] for p in parts])
