"""A cup generated from parameters: an open cylinder made of a base disk and flat wall segments.

The wall is a ring of thin boxes rather than a mesh so that PyBullet collides with the true hollow
shape (a convex hull would fill the cup) and a gripper can close on the rim wall, one finger inside
and one outside. The body frame is at the centre of the cup's bottom face.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .urdf import Link, Shape, urdf_text

Rgba = tuple[float, float, float, float]


@dataclass(frozen=True)
class CupGeometry:
    radius: float = 0.045  # outer radius
    height: float = 0.09
    wall: float = 0.005  # wall and base thickness
    segments: int = 20

    @property
    def segment_angles(self) -> np.ndarray:
        """Yaw (in the cup frame) of the outward normal of each wall segment."""
        return np.arange(self.segments) * (2 * np.pi / self.segments)

    @property
    def wall_radius(self) -> float:
        """Distance from the axis to the middle of the wall: where the fingers close on it."""
        return self.radius - self.wall / 2


def cup_urdf(rgba: Rgba, geometry: CupGeometry = CupGeometry(), mass: float = 0.1) -> str:
    g = geometry
    base = Shape("cylinder", (g.radius, g.wall), xyz=(0.0, 0.0, g.wall / 2), rgba=rgba)
    # Segments as long as the outer chord, so that neighbours meet on the outside without gaps.
    chord = 2 * g.radius * np.tan(np.pi / g.segments)
    wall_height = g.height - g.wall
    walls = [
        Shape("box", (g.wall, chord, wall_height),
              xyz=(g.wall_radius * np.cos(a), g.wall_radius * np.sin(a), g.wall + wall_height / 2),
              rpy=(0.0, 0.0, a), rgba=rgba)
        for a in g.segment_angles
    ]
    return urdf_text("cup", [Link("base", [base, *walls], mass)])
