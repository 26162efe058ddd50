"""A jar and its lid generated from parameters.

Every body here has its frame at the centre of its bounding box, which is also where
the URDF writer puts the centre of mass, so that `World.pose` (the centre-of-mass frame) is the body
frame and the geometry's key points below are offsets in that frame.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .ring import ring_shapes
from .urdf import Link, Rgba, Shape, urdf_text


@dataclass(frozen=True)
class JarGeometry:
    radius: float = 0.035  # outer radius
    height: float = 0.08
    wall: float = 0.005  # wall and floor thickness

    @property
    def inner_radius(self) -> float:
        return self.radius - self.wall

    @property
    def rim(self) -> np.ndarray:
        """Centre of the opening, where the lid's disc comes to rest, in the jar frame."""
        return np.array([0.0, 0.0, self.height / 2])


@dataclass(frozen=True)
class LidGeometry:
    """A disc wider than the jar resting on its rim, a plug underneath that drops into the opening and
    centres the lid, and a knob on top, narrow enough for the gripper."""

    radius: float = 0.04
    thickness: float = 0.01
    plug_clearance: float = 0.005  # radial play of the plug in the jar's opening
    plug_depth: float = 0.008
    knob_radius: float = 0.012
    knob_height: float = 0.025

    @property
    def height(self) -> float:
        return self.plug_depth + self.thickness + self.knob_height

    def disc_bottom(self) -> np.ndarray:
        """Centre of the disc's underside (the face that rests on the rim), in the lid frame."""
        return np.array([0.0, 0.0, self.plug_depth - self.height / 2])

    def knob_grasp(self) -> np.ndarray:
        """Where the grasp link closes on the knob: high enough that the fingertips clear the disc."""
        return np.array([0.0, 0.0, self.height / 2 - 0.01])


def jar_urdf(rgba: Rgba, geometry: JarGeometry = JarGeometry(), mass: float = 0.3) -> str:
    g = geometry
    bottom = -g.height / 2
    floor = Shape("cylinder", (g.radius, g.wall), xyz=(0.0, 0.0, bottom + g.wall / 2), rgba=rgba)
    wall_height = g.height - g.wall
    wall = ring_shapes(g.inner_radius, g.wall, wall_height, bottom + g.wall + wall_height / 2, rgba)
    return urdf_text("jar", [Link("base", [floor, *wall], mass)])


def lid_urdf(rgba: Rgba, jar: JarGeometry = JarGeometry(), geometry: LidGeometry = LidGeometry(),
             mass: float = 0.05) -> str:
    g = geometry
    bottom = -g.height / 2
    plug = Shape("cylinder", (jar.inner_radius - g.plug_clearance, g.plug_depth),
                 xyz=(0.0, 0.0, bottom + g.plug_depth / 2), rgba=rgba)
    disc = Shape("cylinder", (g.radius, g.thickness), xyz=(0.0, 0.0, bottom + g.plug_depth + g.thickness / 2),
                 rgba=rgba)
    knob = Shape("cylinder", (g.knob_radius, g.knob_height), xyz=(0.0, 0.0, g.height / 2 - g.knob_height / 2),
                 rgba=rgba)
    return urdf_text("lid", [Link("base", [plug, disc, knob], mass)])
