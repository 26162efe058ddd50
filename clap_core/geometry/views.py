"""Three orthographic canonical views of the scene cube (top, front, side), rendered from a point cloud.

Conventions (shared by every module of `clap_core.geometry`):
- A view is axis-aligned: image columns (u) follow one world axis, rows (v) another, and the view looks
  along the third. `ViewAxes` spells this out, e.g. the top view has u="+y", v="+x", depth="-z": columns
  go towards +y, rows towards +x, and depth grows towards -z (the viewer is above the cube).
- Continuous pixel coordinates have pixel centres at integers: pixel (u, v) covers [u-0.5, u+0.5) x
  [v-0.5, v+0.5), the convention of matplotlib's imshow and OpenCV. Integer pixel indices are
  `floor(u + 0.5), floor(v + 0.5)`.
- Depth is the distance in cloud units (metres for a world-frame cloud) from the cube face the view
  looks from, along the view axis.
- Rendered images are channel-first: (..., V, C, R, R) for rgb and xyz, (..., V, R, R) for depth and mask;
  empty pixels hold zeros and mask False.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import torch

from ..sim.world import SCENE_BOUNDS

Bounds = tuple[tuple[float, float, float], tuple[float, float, float]]
ArrayLike = np.ndarray | torch.Tensor
_AXES = "xyz"


@dataclass(frozen=True)
class ViewAxes:
    """Which world axis (with its direction) runs along an image's columns (u), rows (v) and depth."""

    name: str
    u: str
    v: str
    depth: str

    def __post_init__(self):
        axes = [self._parse(s)[0] for s in (self.u, self.v, self.depth)]
        if sorted(axes) != [0, 1, 2]:
            raise ValueError(f"view {self.name!r}: u, v and depth must use each of x, y, z once, got "
                             f"{self.u}, {self.v}, {self.depth}")

    @staticmethod
    def _parse(spec: str) -> tuple[int, float]:
        if len(spec) != 2 or spec[0] not in "+-" or spec[1] not in _AXES:
            raise ValueError(f"an axis is written like '+x' or '-z', got {spec!r}")
        return _AXES.index(spec[1]), 1.0 if spec[0] == "+" else -1.0

    def parsed(self) -> tuple[tuple[int, float], tuple[int, float], tuple[int, float]]:
        """(axis index, sign) for u, v and depth."""
        return self._parse(self.u), self._parse(self.v), self._parse(self.depth)


# Oriented as a person facing the robot from the front camera (at +x) would draw them: the top and front
# views share their columns (+y), the side view is seen from the robot's left (+y, where left_shoulder is).
CANONICAL_VIEWS = (
    ViewAxes("top", u="+y", v="+x", depth="-z"),
    ViewAxes("front", u="+y", v="-z", depth="-x"),
    ViewAxes("side", u="-x", v="-z", depth="-y"),
)


@dataclass(frozen=True)
class ViewGeometry:
    """The box the views look at (world or zoomed frame), the image resolution and the views' axes."""

    bounds: Bounds = SCENE_BOUNDS
    resolution: int = 224
    views: tuple[ViewAxes, ...] = CANONICAL_VIEWS

    @property
    def lower(self) -> np.ndarray:
        return np.asarray(self.bounds[0], dtype=np.float64)

    @property
    def upper(self) -> np.ndarray:
        return np.asarray(self.bounds[1], dtype=np.float64)

    @property
    def centre(self) -> np.ndarray:
        return (self.lower + self.upper) / 2

    @property
    def pixel_size(self) -> np.ndarray:
        """Extent of one pixel along each world axis (3,)."""
        return (self.upper - self.lower) / self.resolution

    @property
    def view_names(self) -> tuple[str, ...]:
        return tuple(view.name for view in self.views)

    def affine(self, like: torch.Tensor | None = None) -> tuple[torch.Tensor, torch.Tensor]:
        """The views as affine maps world -> (u, v, depth): `uvd = A @ p + b`, A (V,3,3), b (V,3).

        Each A is a signed, scaled permutation (the views are axis-aligned); the tensors take the dtype
        and device of `like` (float64 on the CPU without it)."""
        lo, hi, r = self.lower, self.upper, self.resolution
        extent = hi - lo
        a = np.zeros((len(self.views), 3, 3))
        b = np.zeros((len(self.views), 3))
        for i, view in enumerate(self.views):
            for row, (axis, sign) in enumerate(view.parsed()):
                # measured from the face the axis starts at: pixels for u and v, cloud units for depth
                per_unit = r / extent[axis] if row < 2 else 1.0
                start = lo[axis] if sign > 0 else hi[axis]
                a[i, row, axis] = sign * per_unit
                b[i, row] = -sign * per_unit * start
            b[i, :2] -= 0.5  # pixel centres at integers
        kwargs = {"dtype": like.dtype, "device": like.device} if like is not None else {"dtype": torch.float64}
        return torch.as_tensor(a, **kwargs), torch.as_tensor(b, **kwargs)

    def inside(self, points: torch.Tensor) -> torch.Tensor:
        """(...,) bool: the point lies in the closed box (False for NaN padding)."""
        lo = torch.as_tensor(self.lower, dtype=points.dtype, device=points.device)
        hi = torch.as_tensor(self.upper, dtype=points.dtype, device=points.device)
        return ((points >= lo) & (points <= hi)).all(dim=-1)


@dataclass
class Views:
    """Rendered views: rgb (...,V,3,R,R) in [0,1], xyz (...,V,3,R,R) in the cloud's frame, depth (...,V,R,R)
    and mask (...,V,R,R) bool. Leading dims are the batch dims of the cloud."""

    rgb: torch.Tensor
    xyz: torch.Tensor
    depth: torch.Tensor
    mask: torch.Tensor


def to_view_coordinates(points: torch.Tensor, geometry: ViewGeometry) -> torch.Tensor:
    """(..., 3) points -> (..., V, 3): continuous pixel u, v and depth in each view."""
    a, b = geometry.affine(like=points)
    return torch.einsum("vij,...j->...vi", a, points) + b


def _cell_maps(geometry: ViewGeometry, like: torch.Tensor) -> tuple[torch.Tensor, ...]:
    """The views as linear maps of a point's position in cell units (g = (p - lower) * R / extent, per
    axis) for the renderer: flattened pixel index (the view's plane, then v * R + u) = W @ floor(g) + c,
    and depth = D @ g + d. W, D (V, 3); c, d (V, 1). Read off the affine maps: a mirrored axis counts
    cells from the other end."""
    a, b = geometry.affine()
    r, nviews = geometry.resolution, len(geometry.views)
    sign = torch.sign(a)  # (V, 3 rows, 3 axes), one non-zero per row
    cell_weights = sign[:, 0] + r * sign[:, 1]
    mirrored = (sign[:, :2].sum(dim=2) < 0).double()  # (V, 2): u, v counted from the upper end
    cell_offsets = (r - 1) * (mirrored[:, 0] + r * mirrored[:, 1]) + torch.arange(nviews) * r * r
    cell_size = torch.as_tensor(geometry.pixel_size)
    depth_weights = a[:, 2] * cell_size
    depth_offsets = a[:, 2] @ torch.as_tensor(geometry.lower) + b[:, 2]
    kwargs = {"dtype": like.dtype, "device": like.device}
    return (cell_weights.to(**kwargs), cell_offsets[:, None].to(**kwargs), depth_weights.to(**kwargs),
            depth_offsets[:, None].to(**kwargs))


def render_views(points: torch.Tensor, colors: torch.Tensor, geometry: ViewGeometry = ViewGeometry(),
                 splat: int = 3) -> Views:
    """Z-buffer the cloud into the geometry's views: in each pixel the point nearest the viewer wins, and
    each point covers a `splat` x `splat` square so that sampled surfaces have no holes.

    points (N,3) or (B,N,3), colors of the same shape, uint8 or floats in [0,1]. Points outside the box
    or NaN (the padding of batched clouds of unequal size) are ignored. Works on any device."""
    if splat < 1 or splat % 2 == 0:
        raise ValueError(f"splat is an odd number of pixels, got {splat}")
    unbatched = points.dim() == 2
    if unbatched:
        points, colors = points[None], colors[None]
    bsz, n, _ = points.shape
    nviews, r = len(geometry.views), geometry.resolution
    cell_weights, cell_offsets, depth_weights, depth_offsets = _cell_maps(geometry, points)

    # Coordinates as rows (3, B*N): on the CPU, elementwise ops that broadcast over a last axis of 3 are
    # several times slower than over long rows. `fuse` stores its clouds this way, so for one cloud this
    # is a view.
    xyz = points.permute(2, 0, 1).reshape(3, -1)
    lower = torch.as_tensor(geometry.lower[:, None], dtype=xyz.dtype, device=xyz.device)
    cells_per_unit = torch.as_tensor(1 / geometry.pixel_size[:, None], dtype=xyz.dtype, device=xyz.device)
    grid = (xyz - lower).mul_(cells_per_unit)  # position in cell units
    keep = torch.nonzero((grid.amin(dim=0) >= 0) & (grid.amax(dim=0) <= r)).squeeze(1)  # NaN fails both
    shape = (bsz, nviews, r, r)
    if len(keep) == 0:  # nothing in the box
        zeros = torch.zeros((*shape[:2], 3, r, r), dtype=points.dtype, device=points.device)
        return _unbatch(Views(zeros, zeros.clone(), zeros[:, :, 0].clone(), zeros[:, :, 0] > 0), unbatched)
    grid = grid.index_select(1, keep)  # (3, M)
    # The views are axis-aligned, so a point's cells along x, y and z give its pixel in every view: a small
    # matmul, exact in floats since the indices stay below 2^24. In-place ops: allocation is a large part
    # of the time of such passes on the CPU.
    cell = grid.floor().clamp_(0, r - 1)  # clamp: the box is closed
    pixel = (cell_weights @ cell).add_(cell_offsets).long()  # (V, M), into the flattened (B, V, R, R)
    if bsz > 1:
        pixel += (keep // n) * (nviews * r * r)
    depth = (depth_weights @ grid).add_(depth_offsets).clamp_(min=0).float()  # (V, M)

    # The key orders by depth (the bits of a non-negative float32 sort like the number), then by the
    # (view, point) entry, so one scatter-min is the z-buffer and the winner is read from the low bits.
    key = depth.view(torch.int32).long().bitwise_left_shift_(32)
    # (an int32 arange: int64's is ten times slower on the CPU)
    key.bitwise_or_(torch.arange(pixel.numel(), dtype=torch.int32, device=xyz.device).view_as(pixel))
    empty = torch.iinfo(torch.int64).max
    zbuf = torch.full((bsz * nviews * r * r,), empty, dtype=torch.int64, device=xyz.device)
    zbuf.scatter_reduce_(0, pixel.reshape(-1), key.reshape(-1), reduce="amin")
    if splat > 1:
        # Splatting each point over a square, then z-buffering, is a min-pool of the z-buffer's keys.
        zbuf = _min_pool(zbuf.view(bsz * nviews, r, r), splat, empty).reshape(-1)

    # Read each pixel's winner from the input cloud (empty pixels read entry 0, then are zeroed).
    mask = zbuf != empty
    entry = torch.where(mask, zbuf & 0xFFFFFFFF, 0)
    source = keep.index_select(0, torch.remainder(entry, len(keep)))  # index into the B*N points
    out_xyz = xyz.index_select(1, source).mul_(mask)  # (3, B*V*R*R)
    out_rgb = colors.reshape(-1, 3).index_select(0, source).to(points.dtype).mul_(mask[:, None])  # (B*V*R*R, 3)
    out_rgb = out_rgb.div_(255) if colors.dtype == torch.uint8 else out_rgb
    out_depth = depth.reshape(-1).index_select(0, entry).to(points.dtype).mul_(mask)

    views = Views(rgb=out_rgb.view(*shape, 3).permute(0, 1, 4, 2, 3),  # channel-first
                  xyz=out_xyz.view(3, *shape).permute(1, 2, 0, 3, 4),
                  depth=out_depth.view(shape), mask=mask.view(shape))
    return _unbatch(views, unbatched)


def _unbatch(views: Views, unbatched: bool) -> Views:
    return Views(*(t[0] for t in (views.rgb, views.xyz, views.depth, views.mask))) if unbatched else views


def _min_pool(image: torch.Tensor, size: int, pad_value: int) -> torch.Tensor:
    """Minimum over each pixel's size x size neighbourhood of (P, R, R) integer images; separable, in two
    passes of shifted minima (max_pool2d has no integer kernel on the CPU)."""
    half, r = size // 2, image.shape[-1]
    padded = torch.full((image.shape[0], r + 2 * half, r + 2 * half), pad_value, dtype=image.dtype,
                        device=image.device)
    padded[:, half:half + r, half:half + r] = image
    rows = padded[:, :, 0:r]
    for offset in range(1, size):
        rows = torch.minimum(rows, padded[:, :, offset:offset + r])
    out = rows[:, 0:r]
    for offset in range(1, size):
        out = torch.minimum(out, rows[:, offset:offset + r])
    return out


def render_views_reference(points: np.ndarray, colors: np.ndarray, geometry: ViewGeometry = ViewGeometry(),
                           splat: int = 3) -> dict[str, np.ndarray]:
    """The same rendering written plainly (numpy, a loop over views and splat offsets), for tests and the
    benchmark. One cloud; returns numpy arrays shaped like `Views`' fields. Ties go to the lower point
    index, as in `render_views`."""
    points = np.asarray(points, dtype=np.float64)
    colors = np.asarray(colors, dtype=np.float64)
    colors = colors / 255 if colors.max(initial=0) > 1 else colors
    r, half = geometry.resolution, splat // 2
    inside = np.all((points >= geometry.lower) & (points <= geometry.upper), axis=1)
    points, colors = points[inside], colors[inside]
    out = {"rgb": [], "xyz": [], "depth": [], "mask": []}
    a, b = (t.numpy() for t in geometry.affine())
    for view in range(len(geometry.views)):
        uvd = points @ a[view].T + b[view]
        u, v = (np.clip(np.floor(uvd[:, i] + 0.5), 0, r - 1).astype(int) for i in (0, 1))
        depth = np.maximum(uvd[:, 2], 0)
        # per pixel, the nearest point: sort by pixel, then depth, then index, and keep each pixel's first
        order = np.lexsort((np.arange(len(depth)), depth, v * r + u))
        first = order[np.unique((v * r + u)[order], return_index=True)[1]]
        zbuf = np.full((r + 2 * half, r + 2 * half), np.inf)
        index = np.full(zbuf.shape, len(depth))
        zbuf[v[first] + half, u[first] + half] = depth[first]
        index[v[first] + half, u[first] + half] = first
        best_depth, best_index = np.full((r, r), np.inf), np.full((r, r), len(depth))
        for dv in range(splat):
            for du in range(splat):
                d, i = zbuf[dv:dv + r, du:du + r], index[dv:dv + r, du:du + r]
                better = (d < best_depth) | ((d == best_depth) & (i < best_index))
                best_depth[better], best_index[better] = d[better], i[better]
        mask = best_index < len(depth)
        safe = np.where(mask, best_index, 0)
        out["mask"].append(mask)
        out["depth"].append(np.where(mask, best_depth, 0))
        out["xyz"].append(np.where(mask, points[safe].transpose(2, 0, 1), 0))
        out["rgb"].append(np.where(mask, colors[safe].transpose(2, 0, 1), 0))
    return {name: np.stack(arrays) for name, arrays in out.items()}
