"""Fusion of the cameras' RGB-D frames into one world-frame point cloud with colours.

Clouds keep a fixed size, one point per pixel, with NaN for the points that are dropped (no depth, outside
the bounds): a batch of observations fuses into one (B, C*H*W, 3) tensor that the renderer takes as it is.
`compact` removes the NaN rows of one cloud, `pad_clouds` batches clouds of unequal size the same way.
"""

from __future__ import annotations

from typing import Mapping, NamedTuple, Sequence

import numpy as np
import torch

from ..sim.cameras import FAR, CameraFrame
from ..sim.world import SCENE_BOUNDS
from .views import Bounds

MAX_DEPTH = FAR - 0.01  # the renderer's far plane: pixels that saw nothing
CAMERA_ARRAYS = ("rgb", "depth", "intrinsics", "extrinsics")


class PointCloud(NamedTuple):
    """points (..., N, 3) float32 world frame, NaN where dropped; colors (..., N, 3) uint8 RGB, as the
    cameras give them (the renderer scales the colours of the pixels it keeps, not of every point)."""

    points: torch.Tensor
    colors: torch.Tensor


def stack_frames(frames: dict[str, CameraFrame]) -> dict[str, np.ndarray]:
    """Live camera frames -> the arrays `fuse` takes (the layout episodes store: camera axis first)."""
    return {name: np.stack([getattr(frame, name) for frame in frames.values()]) for name in CAMERA_ARRAYS}


def fuse(rgb, depth, intrinsics, extrinsics, bounds: Bounds | None = SCENE_BOUNDS,
         max_depth: float = MAX_DEPTH, device: torch.device | str | None = None) -> PointCloud:
    """Unproject every camera's pixels to the world frame and concatenate them.

    rgb (..., C, H, W, 3) uint8, depth (..., C, H, W) metres, intrinsics (..., C, 3, 3), extrinsics
    (..., C, 4, 4) camera-to-world with OpenCV axes; numpy arrays or tensors, any leading batch dims (an
    episode's `obs/*` arrays fuse all its observations at once). Points beyond `max_depth` or outside
    `bounds` (None: keep all) become NaN; the renderer crops to its own box, so a cloud that is only
    rendered can skip this step. Pixel (j, i)'s ray is K^-1 [j + 0.5, i + 0.5, 1], as in
    `clap_core.sim.cameras.unproject`: the cameras' intrinsics carry where their renderer samples a pixel
    (PyBullet's CPU renderer: not at the centre), so the points lie on the surfaces the pixels saw.
    Episodes recorded before that (principal point at size / 2) unproject 1-2 mm off."""
    depth = torch.as_tensor(depth, device=device).float()
    k = torch.as_tensor(intrinsics, device=depth.device).float()
    pose = torch.as_tensor(extrinsics, device=depth.device).float()
    h, w = depth.shape[-2:]
    v, u = torch.meshgrid(torch.arange(h, device=depth.device) + 0.5,
                          torch.arange(w, device=depth.device) + 0.5, indexing="ij")
    pixels = torch.stack([u, v, torch.ones_like(u)]).reshape(3, -1)  # homogeneous, (3, H*W)
    # Each pixel's world-frame ray per metre of depth, R K^-1 [u, v, 1]: one matmul per camera. Points are
    # computed as coordinate rows (..., 3, N), which the renderer's elementwise ops run fastest on, and
    # returned as a transposed view.
    rays = (pose[..., :3, :3] @ torch.linalg.inv(k)) @ pixels  # (..., C, 3, H*W)
    flat_depth = depth.reshape(*depth.shape[:-2], 1, -1)
    world = rays.mul_(flat_depth).add_(pose[..., :3, 3, None])
    drop = flat_depth >= max_depth
    if bounds is not None:
        lo, hi = (torch.tensor(b, dtype=world.dtype, device=world.device)[:, None] for b in bounds)
        drop |= ((world < lo) | (world > hi)).any(dim=-2, keepdim=True)
    world.masked_fill_(drop, torch.nan)
    batch = depth.shape[:-3]
    world = world.transpose(-3, -2).reshape(*batch, 3, -1)  # cameras side by side: (..., 3, C*H*W)
    colors = torch.as_tensor(rgb, device=depth.device)
    return PointCloud(world.transpose(-1, -2), colors.reshape(*batch, -1, 3))


def fuse_observation(observation: Mapping[str, np.ndarray], **options) -> PointCloud:
    """`fuse` the camera arrays of an observation as episodes store it (`Episode.keyframe_observation(k)`,
    or an episode's `observations` with their leading observation axis) or as `stack_frames` makes it;
    other fields (gripper pose, segmentation...) are ignored. `options` go to `fuse`."""
    return fuse(*(observation[name] for name in CAMERA_ARRAYS), **options)


def compact(cloud: PointCloud) -> PointCloud:
    """One cloud (N, 3) without its NaN points."""
    keep = ~torch.isnan(cloud.points).any(dim=-1)
    return PointCloud(cloud.points[keep], cloud.colors[keep])


def pad_clouds(clouds: Sequence[PointCloud]) -> PointCloud:
    """Batch clouds of unequal size into (B, N_max, 3), NaN-padded as `fuse` drops points."""
    n = max(len(c.points) for c in clouds)
    points = torch.full((len(clouds), n, 3), torch.nan, dtype=clouds[0].points.dtype, device=clouds[0].points.device)
    colors = torch.zeros((len(clouds), n, 3), dtype=clouds[0].colors.dtype, device=clouds[0].colors.device)
    for i, cloud in enumerate(clouds):
        points[i, :len(cloud.points)] = cloud.points
        colors[i, :len(cloud.colors)] = cloud.colors
    return PointCloud(points, colors)


def to_open3d(cloud: PointCloud):
    """One cloud as an `open3d.geometry.PointCloud` (colours in [0, 1]), NaN points dropped.

    open3d is imported in the functions that use it only: it needs the system's libusb-1.0, and nothing else
    in the geometry package depends on it."""
    import open3d as o3d

    cloud = compact(cloud)
    o3d_cloud = o3d.geometry.PointCloud(o3d.utility.Vector3dVector(cloud.points.cpu().double().numpy()))
    o3d_cloud.colors = o3d.utility.Vector3dVector(cloud.colors.cpu().double().numpy() / 255)
    return o3d_cloud


def voxel_downsample(cloud: PointCloud, voxel_size: float) -> PointCloud:
    """One cloud reduced to the mean point and colour (rounded) of each occupied voxel (open3d), NaN
    points dropped."""
    down = to_open3d(cloud).voxel_down_sample(voxel_size)
    device = cloud.points.device
    colors = np.round(np.asarray(down.colors) * 255).astype(np.uint8)
    return PointCloud(torch.as_tensor(np.asarray(down.points), dtype=cloud.points.dtype, device=device),
                      torch.as_tensor(colors, device=device))
