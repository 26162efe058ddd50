"""A light bulb (a glass sphere on a cylindrical screw base) and sockets it stands in: a small stand on
the table and a lamp holder (a pedestal with the socket cup on top). Body frames are at the centre of
the bounding box, which is also the centre of mass, so that `World.pose` is the body frame."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .ring import ring_shapes
from .urdf import Link, Rgba, Shape, urdf_text

METAL: Rgba = (0.55, 0.55, 0.5, 1.0)


@dataclass(frozen=True)
class BulbGeometry:
    glass_radius: float = 0.025
    base_radius: float = 0.012
    base_height: float = 0.025
    neck_overlap: float = 0.007  # how far the glass sinks onto the base

    @property
    def height(self) -> float:
        return self.base_height - self.neck_overlap + 2 * self.glass_radius

    def base_bottom(self) -> np.ndarray:
        """Centre of the bottom of the screw base, in the bulb frame."""
        return np.array([0.0, 0.0, -self.height / 2])

    def glass_centre(self) -> np.ndarray:
        """Centre of the glass sphere, where the fingers close on it, in the bulb frame."""
        return np.array([0.0, 0.0, self.height / 2 - self.glass_radius])


@dataclass(frozen=True)
class SocketGeometry:
    """A pedestal with a socket cup on top that takes the bulb's screw base."""

    pedestal_radius: float
    pedestal_height: float
    cup_inner_radius: float = 0.016  # a few millimetres of play around the bulb's base
    cup_wall: float = 0.004
    cup_height: float = 0.018

    @property
    def height(self) -> float:
        return self.pedestal_height + self.cup_height

    def floor(self) -> np.ndarray:
        """Centre of the socket's floor, where the bulb's base bottom rests, in the socket frame."""
        return np.array([0.0, 0.0, self.pedestal_height - self.height / 2])


STAND = SocketGeometry(pedestal_radius=0.028, pedestal_height=0.01)
LAMP_HOLDER = SocketGeometry(pedestal_radius=0.045, pedestal_height=0.06, cup_inner_radius=0.017)


def bulb_urdf(glass_rgba: Rgba, geometry: BulbGeometry = BulbGeometry(), mass: float = 0.04) -> str:
    g = geometry
    bottom = -g.height / 2
    base = Shape("cylinder", (g.base_radius, g.base_height), xyz=(0.0, 0.0, bottom + g.base_height / 2), rgba=METAL)
    glass = Shape("sphere", (g.glass_radius,), xyz=tuple(g.glass_centre()), rgba=glass_rgba)
    return urdf_text("bulb", [Link("base", [base, glass], mass)])


def socket_urdf(geometry: SocketGeometry, rgba: Rgba, cup_rgba: Rgba = METAL) -> str:
    g = geometry
    bottom = -g.height / 2
    pedestal = Shape("cylinder", (g.pedestal_radius, g.pedestal_height),
                     xyz=(0.0, 0.0, bottom + g.pedestal_height / 2), rgba=rgba)
    cup = ring_shapes(g.cup_inner_radius, g.cup_wall, g.cup_height, bottom + g.pedestal_height + g.cup_height / 2,
                      cup_rgba, segments=12)
    return urdf_text("socket", [Link("base", [pedestal, *cup], 0.0)])
