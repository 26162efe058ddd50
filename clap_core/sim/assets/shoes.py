"""A simple shoe, a compound of boxes and upright cylinders: a sole rounded at both ends, a low toe box,
and a heel collar (a ring of walls around the ankle opening, an insole inside) narrow enough to pinch.

Shoe frame (the URDF base): x runs from the heel to the toe, z is up, and the origin is the centre of the
shoe's bounding box, so that it coincides with the inertial frame PyBullet reports as the base pose.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .urdf import Link, Rgba, Shape, urdf_text


@dataclass(frozen=True)
class ShoeParams:
    """Sizes in metres: full length, sole width and thickness, heights of the toe box and of the collar's
    top above the ground."""

    length: float = 0.17
    sole_width: float = 0.062
    sole_thickness: float = 0.015
    toe_height: float = 0.045
    height: float = 0.075
    collar_length: float = 0.065
    upper_width: float = 0.052  # across the collar: what the fingers close on
    wall: float = 0.008  # of the collar ring
    mass: float = 0.1
    sole_rgba: Rgba = (0.92, 0.92, 0.88, 1.0)
    upper_rgba: Rgba = (0.16, 0.22, 0.48, 1.0)
    insole_rgba: Rgba = (0.10, 0.10, 0.10, 1.0)

    @property
    def collar_span(self) -> tuple[float, float]:
        """x of the collar's back and front faces; the back lines up with the sole's rounded heel."""
        back = -self.length / 2 + (self.sole_width - self.upper_width) / 2
        return back, -self.length / 2 + self.collar_length

    def collar_point(self, depth: float) -> np.ndarray:
        """The middle of the collar, `depth` below its top, in the shoe frame: where to pinch it."""
        return np.array([sum(self.collar_span) / 2, 0.0, self.height / 2 - depth])


def shoe_urdf(p: ShoeParams = ShoeParams()) -> str:
    """Rounded visuals over a few collision boxes (sole, toe block, the collar's sides): contacts stay few
    while the shoe lies in the box, and the fingers close on the collar's true sides."""
    half_length, bottom = p.length / 2, -p.height / 2
    sole_r, upper_r = p.sole_width / 2, p.upper_width / 2
    top_of_sole = bottom + p.sole_thickness
    heel_x, collar_front = p.collar_span
    toe_centre, toe_tip = half_length - sole_r, half_length - sole_r + upper_r
    upper, collar = p.toe_height - p.sole_thickness, p.height - p.sole_thickness
    inner_length = collar_front - heel_x - 2 * p.wall

    def box(size, x, z_low, rgba=None, y=0.0, collide=False, visual=True) -> Shape:
        return Shape("box", size, xyz=(x, y, z_low + size[2] / 2), rgba=rgba, collide=collide, visual=visual)

    def post(radius, height, x, z_low, rgba) -> Shape:
        return Shape("cylinder", (radius, height), xyz=(x, 0.0, z_low + height / 2), rgba=rgba, collide=False)

    collision = [
        box((p.length, p.sole_width, p.sole_thickness), 0.0, bottom, collide=True, visual=False),
        box((toe_tip - collar_front, p.upper_width, upper), (collar_front + toe_tip) / 2, top_of_sole, collide=True,
            visual=False),
    ]
    sole = [box((p.length - 2 * sole_r, p.sole_width, p.sole_thickness), 0.0, bottom, p.sole_rgba)] + [
        post(sole_r, p.sole_thickness, x * (half_length - sole_r), bottom, p.sole_rgba) for x in (-1, 1)]
    toe = [box((toe_centre - collar_front, p.upper_width, upper), (collar_front + toe_centre) / 2, top_of_sole,
               p.upper_rgba), post(upper_r, upper, toe_centre, top_of_sole, p.upper_rgba)]
    # the collar: a ring of heel, sides and front wall around the ankle opening, an insole inside
    collar_ring = [box((p.wall, p.upper_width, collar), x, top_of_sole, p.upper_rgba)
                   for x in (heel_x + p.wall / 2, collar_front - p.wall / 2)]
    collar_ring += [box((inner_length, p.wall, collar), (heel_x + collar_front) / 2, top_of_sole, p.upper_rgba,
                        y=y * (upper_r - p.wall / 2), collide=True) for y in (-1, 1)]
    insole = box((inner_length, p.upper_width - 2 * p.wall, 0.002), (heel_x + collar_front) / 2, top_of_sole,
                 p.insole_rgba)
    return urdf_text("shoe", [Link("base", collision + sole + toe + collar_ring + [insole], p.mass)])
