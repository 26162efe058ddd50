"""A cup generated from parameters: an open cylinder made of a base disk and flat wall segments.

The wall is a ring of thin boxes (`ring`), so a gripper can close on the rim wall, one finger inside
and one outside. A flared cup (rim wider than the bottom) has its segments leaning outwards, so that
identical cups nest. The body frame is at the centre of the cup's bottom face.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .ring import ring_shapes
from .urdf import Link, Rgba, Shape, urdf_text


@dataclass(frozen=True)
class CupGeometry:
    radius: float = 0.045  # outer radius at the bottom
    height: float = 0.09
    wall: float = 0.005  # wall and base thickness
    segments: int = 20
    flare: float = 0.0  # how much wider the rim is than the bottom (outer radius); > 0 makes cups nest

    @property
    def segment_angles(self) -> np.ndarray:
        """Yaw (in the cup frame) of the outward normal of each wall segment."""
        return np.arange(self.segments) * (2 * np.pi / self.segments)

    @property
    def rim_radius(self) -> float:
        return self.radius + self.flare

    @property
    def lean(self) -> float:
        """Angle of the wall from the vertical."""
        return float(np.arctan2(self.flare, self.height - self.wall))

    def wall_radius(self, below_rim: float = 0.0) -> float:
        """Distance from the axis to the middle of the wall, `below_rim` under the rim: where the fingers
        close on it."""
        return self.rim_radius - self.wall / (2 * np.cos(self.lean)) - below_rim * np.tan(self.lean)

    @property
    def nest_rise(self) -> float:
        """How much higher a flared cup stands inside an identical one than on the table: its outer wall
        rests on the other's inner wall, one wall thickness further in."""
        return self.wall / np.sin(self.lean)


def cup_urdf(rgba: Rgba, geometry: CupGeometry = CupGeometry(), mass: float = 0.1) -> str:
    g = geometry
    base = Shape("cylinder", (g.radius, g.wall), xyz=(0.0, 0.0, g.wall / 2), rgba=rgba)
    wall_height = g.height - g.wall
    # the wall's middle at mid-height: half a wall thickness in from the outer surface, across the leaning wall
    radial = g.radius + g.flare / 2 - g.wall / 2 * np.cos(g.lean)
    z = g.wall + wall_height / 2 + g.wall / 2 * np.sin(g.lean)
    walls = ring_shapes(radial - g.wall / 2, g.wall, wall_height, z, rgba, g.segments, flare=-g.lean)
    return urdf_text("cup", [Link("base", [base, *walls], mass)])
