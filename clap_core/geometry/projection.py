"""Pixel <-> 3D through the canonical views, and lifting per-view heatmaps to a 3D point as RVT-2 does.

Pixel coordinates follow `views`: continuous, pixel centres at integers, (u, v) = (column, row)."""

from __future__ import annotations

import torch

from .views import ViewGeometry, to_view_coordinates


def project(points: torch.Tensor, geometry: ViewGeometry = ViewGeometry()) -> tuple[torch.Tensor, torch.Tensor]:
    """(..., 3) points -> their pixels (..., V, 2) as (u, v) in each view, and (...,) whether inside the box
    (a point outside projects off the images in at least one view).

    The box is closed, as the renderer's: a point on an upper face would land on the image's far edge,
    u = R - 0.5, whose pixel index floor(u + 0.5) = R does not exist, and rounding can put a point on a
    lower face just below -0.5; inside points are kept within [-0.5, R - 0.5), in the pixels where the
    renderer draws them."""
    uv, inside = to_view_coordinates(points, geometry)[..., :2], geometry.inside(points)
    edge = torch.nextafter(torch.tensor(geometry.resolution - 0.5, dtype=uv.dtype, device=uv.device),
                           torch.tensor(0.0, dtype=uv.dtype, device=uv.device))
    return torch.where(inside[..., None, None], uv.clamp(min=-0.5, max=edge), uv), inside


def point_from_pixels(pixels: torch.Tensor, geometry: ViewGeometry = ViewGeometry(),
                      visible: torch.Tensor | None = None, spread: torch.Tensor | None = None) -> torch.Tensor:
    """The 3D point (..., 3) that best explains pixel positions (..., V, 2) in the views, in least squares
    over the views where `visible` (..., V) is True (all by default).

    The views are axis-aligned, so the normal equations are diagonal: each coordinate is the mean of the
    estimates of the views that see it, and a coordinate that no visible view sees is NaN. With `spread`
    (..., V, 2), each pixel coordinate's standard deviation in pixels (positive), the mean is weighted by
    the inverse variances: the most likely point under independent Gaussian errors, so that a view that
    cannot see where a point is (a flat target seen edge-on) gives way to one that can."""
    pixels = pixels if pixels.is_floating_point() else pixels.double()
    a, b = geometry.affine(like=pixels)
    a2, b2 = a[:, :2], b[:, :2]  # (V,2,3), (V,2): the rows of u and v
    weight = torch.ones(pixels.shape, dtype=pixels.dtype, device=pixels.device)
    if visible is not None:
        weight = weight * visible.to(pixels.dtype)[..., None]
    if spread is not None:
        spread = torch.as_tensor(spread, dtype=pixels.dtype, device=pixels.device)
        if spread.shape[-2:] != pixels.shape[-2:] or not bool((spread > 0).all()):
            raise ValueError(f"spread must be positive pixel deviations shaped like the pixels {tuple(pixels.shape)}, "
                             f"got {tuple(spread.shape)}")
        weight = weight / spread ** 2
    # sum_v A_v^T W_v A_v p = sum_v A_v^T W_v (pixel_v - b_v), W_v the weights of the view's u and v rows:
    # a diagonal left-hand side
    diagonal = torch.einsum("...vk,vki,vki->...i", weight, a2, a2)
    rhs = torch.einsum("...vk,vki,...vk->...i", weight, a2, pixels - b2)
    return torch.where(diagonal > 0, rhs / diagonal.clamp(min=torch.finfo(pixels.dtype).tiny), torch.nan)


def check_heatmaps(heatmaps: torch.Tensor, geometry: ViewGeometry) -> None:
    """Logits (..., V, R, R) for this geometry's V views at its resolution R, floating point, all finite."""
    views, r = len(geometry.views), geometry.resolution
    if heatmaps.dim() < 3 or tuple(heatmaps.shape[-3:]) != (views, r, r):
        raise ValueError(f"heatmaps must be shaped (..., {views}, {r}, {r}) for {views} views at {r} px, "
                         f"got {tuple(heatmaps.shape)}")
    if not heatmaps.is_floating_point():
        raise ValueError(f"heatmaps are logits in a floating-point dtype, got {heatmaps.dtype}")
    if not torch.isfinite(heatmaps).all():
        raise ValueError("heatmaps hold NaN or infinite logits")


def _pair_maps(heatmaps: torch.Tensor, geometry: ViewGeometry) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
    """The softmaxed heatmaps (B,V,R,R) as 2D maps over world-axis pairs in ascending order: (yz, xz, xy),
    e.g. xz[b, i, k] is the value at the projection of the cell (x_i, *, z_k)."""
    probs = torch.softmax(heatmaps.flatten(-2), dim=-1).view_as(heatmaps)
    maps: dict[int, torch.Tensor] = {}
    for i, view in enumerate(geometry.views):
        (u_axis, u_sign), (v_axis, v_sign), (depth_axis, _) = view.parsed()
        m = probs[:, i]  # (B, rows = v, columns = u)
        flips = [d for d, sign in ((1, v_sign), (2, u_sign)) if sign < 0]
        m = torch.flip(m, flips) if flips else m  # ascending along both world axes
        maps[depth_axis] = (m.transpose(1, 2) if v_axis > u_axis else m).contiguous()
    if sorted(maps) != [0, 1, 2] or len(geometry.views) != 3:
        raise ValueError("heatmap lifting needs three views looking along x, y and z")
    return maps[0], maps[1], maps[2]


def lift_heatmaps(heatmaps: torch.Tensor, geometry: ViewGeometry = ViewGeometry(),
                  buffer_elements: int = 1 << 19) -> tuple[torch.Tensor, torch.Tensor]:
    """RVT-2's 2D -> 3D step: softmax each view's heatmap (logits (..., V, R, R)), score every cell centre
    of the R^3 grid by the mean of the views' values at its projections, return the best cell's centre
    (..., 3) and its score (...,).

    Exact and fast because the views are axis-aligned: a cell (i, j, k) projects onto one pixel per view,
    so its score is (xy[i,j] + yz[j,k] + xz[i,k]) / 3, and the maximum over k can be taken before adding
    xy: max_k (yz[j,k] + xz[i,k]) is a max-plus product, evaluated a few x-slices at a time in a buffer
    of about `buffer_elements` that stays in cache.

    A flat heatmap (every logit equal) scores every cell 1 / R^2: ties go to the first cell in (x, y, z)
    order, so it returns the centre of the box's lower corner cell, `geometry.lower + pixel_size / 2`, with
    score 1 / R^2. Heatmaps whose shape does not match the geometry, or with NaN or infinite logits, are a
    ValueError."""
    check_heatmaps(heatmaps, geometry)
    batch_shape = heatmaps.shape[:-3]
    heatmaps = heatmaps.reshape(-1, *heatmaps.shape[-3:])
    yz, xz, xy = _pair_maps(heatmaps, geometry)
    bsz, r = heatmaps.shape[0], geometry.resolution
    chunk = min(r, max(1, buffer_elements // (bsz * r * r)))
    best_over_z = torch.empty((bsz, r, r), dtype=heatmaps.dtype, device=heatmaps.device)
    buffer = torch.empty((bsz, chunk, r, r), dtype=heatmaps.dtype, device=heatmaps.device)
    for start in range(0, r, chunk):
        stop = min(start + chunk, r)
        pair_sum = buffer[:, :stop - start]
        torch.add(yz[:, None], xz[:, start:stop, None], out=pair_sum)  # (B, x-chunk, y, z)
        torch.amax(pair_sum, dim=-1, out=best_over_z[:, start:stop])
    score, cell_xy = (best_over_z + xy).flatten(1).max(dim=1)  # the first best (x, y), as a flat argmax
    i, j = cell_xy // r, cell_xy % r
    batch = torch.arange(bsz, device=heatmaps.device)
    k = (yz[batch, j] + xz[batch, i]).argmax(dim=-1)
    point = _cell_centre((i * r + j) * r + k, geometry, heatmaps)
    return point.view(*batch_shape, 3), (score / 3).view(batch_shape)


def _cell_centre(flat_cell: torch.Tensor, geometry: ViewGeometry, like: torch.Tensor) -> torch.Tensor:
    r = geometry.resolution
    index = torch.stack([flat_cell // (r * r), (flat_cell // r) % r, flat_cell % r], dim=-1)
    lower = torch.as_tensor(geometry.lower, dtype=like.dtype, device=like.device)
    size = torch.as_tensor(geometry.pixel_size, dtype=like.dtype, device=like.device)
    return lower + (index + 0.5) * size


def lift_heatmaps_reference(heatmaps: torch.Tensor, geometry: ViewGeometry = ViewGeometry(),
                            points_per_chunk: int = 1 << 20) -> tuple[torch.Tensor, torch.Tensor]:
    """Brute force for tests and the benchmark: project every grid cell centre into every view with
    `project`, read the softmaxed heatmaps there, average, take the argmax. Same inputs and outputs as
    `lift_heatmaps`."""
    check_heatmaps(heatmaps, geometry)
    batch_shape = heatmaps.shape[:-3]
    heatmaps = heatmaps.reshape(-1, *heatmaps.shape[-3:])
    bsz, r = heatmaps.shape[0], heatmaps.shape[-1]
    probs = torch.softmax(heatmaps.flatten(-2), dim=-1)  # (B, V, R*R)
    best_score = torch.full((bsz,), -torch.inf, dtype=heatmaps.dtype, device=heatmaps.device)
    best_cell = torch.zeros((bsz,), dtype=torch.long, device=heatmaps.device)
    for start in range(0, r ** 3, points_per_chunk):
        cells = torch.arange(start, min(start + points_per_chunk, r ** 3), device=heatmaps.device)
        pixels, _ = project(_cell_centre(cells, geometry, heatmaps), geometry)  # (n, V, 2)
        uv = (pixels + 0.5).floor().long().clamp(0, r - 1)
        flat = (uv[..., 1] * r + uv[..., 0]).T  # (V, n)
        score = torch.gather(probs, 2, flat.expand(bsz, -1, -1)).mean(dim=1)  # (B, n)
        value, cell = score.max(dim=1)
        better = value > best_score
        best_score = torch.where(better, value, best_score)
        best_cell = torch.where(better, cells[cell], best_cell)
    return _cell_centre(best_cell, geometry, heatmaps).view(*batch_shape, 3), best_score.view(batch_shape)
