"""Crop-and-zoom (RVT-2's fine stage): re-centre the cloud on a keypoint and scale it by a zoom factor, so
that the same views show a cube `zoom` times smaller around the keypoint at `zoom` times the detail.

The zoomed frame maps `centre` to the view box's centre: p' = pivot + zoom * (p - centre). Points that
leave the box are cropped by the renderer. Rotations are unchanged (a uniform scale and a translation)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import torch

from ..sim.action import Action
from .views import ArrayLike, ViewGeometry, Views, render_views


@dataclass(frozen=True)
class CropZoom:
    """centre: the keypoint (3,), or (..., 3) with batch dims that broadcast against the points (e.g.
    (B, 1, 3) for clouds (B, N, 3), (B, 3) for keypoints (B, 3)); pivot: the view box's centre."""

    centre: ArrayLike
    zoom: float = 4.0
    pivot: tuple[float, float, float] = tuple(float(c) for c in ViewGeometry().centre)

    @classmethod
    def around(cls, centre: ArrayLike, geometry: ViewGeometry = ViewGeometry(), zoom: float = 4.0) -> "CropZoom":
        return cls(centre, zoom, tuple(float(c) for c in geometry.centre))

    def _terms(self, points: ArrayLike) -> tuple[ArrayLike, ArrayLike]:
        if isinstance(points, torch.Tensor):
            as_tensor = lambda x: torch.as_tensor(x, dtype=points.dtype, device=points.device)  # noqa: E731
            return as_tensor(self.centre), as_tensor(self.pivot)
        return np.asarray(self.centre, dtype=np.float64), np.asarray(self.pivot, dtype=np.float64)

    def apply(self, points: ArrayLike) -> ArrayLike:
        """World -> zoomed frame, (..., 3) numpy or torch."""
        centre, pivot = self._terms(points)
        return pivot + self.zoom * (points - centre)

    def invert(self, points: ArrayLike) -> ArrayLike:
        """Zoomed frame -> world, (..., 3): e.g. the point lifted from the zoomed views' heatmaps."""
        centre, pivot = self._terms(points)
        return centre + (points - pivot) / self.zoom

    def apply_action(self, action: Action) -> Action:
        """The action's position in the zoomed frame; orientation and flags unchanged."""
        return action.moved_to(self.apply(np.asarray(action.position)))

    def invert_action(self, action: Action) -> Action:
        return action.moved_to(self.invert(np.asarray(action.position)))

    def render(self, points: torch.Tensor, colors: torch.Tensor, geometry: ViewGeometry = ViewGeometry(),
               splat: int = 7) -> Views:
        """The zoomed views of a world-frame cloud: xyz and depth are in the zoomed frame.

        The splat is wider than for the full scene: 256 px cameras sample the table every 3-4 mm, and at
        about 1.1 mm per zoomed pixel a 3x3 splat leaves stripes of holes (7x7 covers 99.6% of the table)."""
        return render_views(self.apply(points), colors, geometry, splat)

