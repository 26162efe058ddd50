"""Open-front shelf units: a box open at the front and divided into stacked compartments (a cupboard,
a safe; the carcass of a drawer cabinet).

Local frame of every unit: origin at the centre of its footprint on the ground, z up, the opening
facing local -x. Loaded with yaw 0 the opening therefore faces the robot, which looks along +x.
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np

from ..transforms import matrix_from_quat, quat_from_yaw, rot_z
from ..world import TABLE_HEIGHT
from .urdf import Link, Rgba, Shape, load_urdf, urdf_text


@dataclass(frozen=True)
class ShelfSpec:
    """Inner sizes of the compartments (bottom to top), wall thickness and an optional solid plinth
    that raises the lowest floor off the ground."""

    inner_width: float
    inner_depth: float
    compartment_heights: tuple[float, ...]
    wall: float = 0.015
    plinth: float = 0.0
    rgba: Rgba = (0.55, 0.4, 0.25, 1.0)
    plinth_rgba: Rgba = (0.25, 0.2, 0.15, 1.0)

    @property
    def outer_depth(self) -> float:
        return self.inner_depth + self.wall  # the back wall; the front is open

    @property
    def outer_width(self) -> float:
        return self.inner_width + 2 * self.wall

    @property
    def floors(self) -> np.ndarray:
        """Height above the ground of each compartment's floor, and last of the top of the roof."""
        steps = np.asarray(self.compartment_heights) + self.wall
        return self.plinth + self.wall + np.concatenate([[0.0], np.cumsum(steps)])

    @property
    def height(self) -> float:
        return float(self.floors[-1])

    def compartment_bounds(self, index: int) -> tuple[np.ndarray, np.ndarray]:
        """Inner volume (lo, hi corners, local frame) of compartment `index` (0 is the lowest)."""
        front = -self.outer_depth / 2
        floor = self.floors[index]
        lo = np.array([front, -self.inner_width / 2, floor])
        hi = np.array([front + self.inner_depth, self.inner_width / 2, floor + self.compartment_heights[index]])
        return lo, hi

    def shapes(self) -> list[Shape]:
        """The panels: one horizontal panel below every floor and above the top compartment, two sides,
        the back, and the plinth."""
        w, t, d = self.inner_width, self.wall, self.inner_depth
        x_inner = -self.outer_depth / 2 + d / 2
        panels = [Shape("box", (d, w, t), xyz=(x_inner, 0.0, float(z) - t / 2), rgba=self.rgba) for z in self.floors]
        side_height = self.height - self.plinth
        for side in (-1, 1):
            panels.append(Shape("box", (self.outer_depth, t, side_height),
                                xyz=(0.0, side * (w + t) / 2, self.plinth + side_height / 2), rgba=self.rgba))
        panels.append(Shape("box", (t, w, side_height), xyz=(self.outer_depth / 2 - t / 2, 0.0,
                                                              self.plinth + side_height / 2), rgba=self.rgba))
        if self.plinth > 0:
            panels.append(Shape("box", (self.outer_depth, self.outer_width, self.plinth),
                                xyz=(0.0, 0.0, self.plinth / 2), rgba=self.plinth_rgba))
        return panels


# The training instances. A cupboard for groceries: one compartment, tall enough for a hand that carries a box
# pointing down into it, wide enough for the hand's 21 cm across its fingers.
CUPBOARD = ShelfSpec(inner_width=0.40, inner_depth=0.24, compartment_heights=(0.25,), wall=0.015, plinth=0.03,
                     rgba=(0.86, 0.82, 0.72, 1.0))
# A cupboard for all seven groceries: two shelves, each with room across for the hand at four places, the
# upper one lower (it takes the short items).
GROCERY_SHELVES = replace(CUPBOARD, inner_width=0.56, compartment_heights=(0.28, 0.20))
# A safe: thick steel walls, three shelves (bottom, middle, top).
SAFE = ShelfSpec(inner_width=0.32, inner_depth=0.22, compartment_heights=(0.15, 0.15, 0.15), wall=0.02,
                 rgba=(0.3, 0.32, 0.35, 1.0))
SAFE_SHELVES = ("bottom", "middle", "top")


def shelf_urdf(spec: ShelfSpec, name: str = "shelves") -> str:
    return urdf_text(name, [Link("carcass", spec.shapes(), mass=0.0)])


class ShelfUnit:
    """A shelf unit standing fixed on the table, with its compartments in world coordinates."""

    def __init__(self, world, spec: ShelfSpec, xy, yaw: float, name: str):
        self.spec, self.yaw = spec, float(yaw)
        self.origin = np.array([xy[0], xy[1], TABLE_HEIGHT])
        self.rotation = rot_z(self.yaw)
        self.body = world.add(name, load_urdf(world, shelf_urdf(spec, name), tuple(self.origin),
                                              tuple(quat_from_yaw(self.yaw)), fixed=True))

    @property
    def inward(self) -> np.ndarray:
        """Unit vector pointing through the opening into the unit."""
        return self.rotation[:, 0]

    @property
    def lateral(self) -> np.ndarray:
        """Unit vector across the opening, horizontal."""
        return self.rotation[:, 1]

    def to_local(self, points) -> np.ndarray:
        return (np.asarray(points, dtype=np.float64) - self.origin) @ self.rotation

    def to_world(self, points) -> np.ndarray:
        return np.asarray(points, dtype=np.float64) @ self.rotation.T + self.origin

    def contains(self, index: int, point) -> bool:
        lo, hi = self.spec.compartment_bounds(index)
        p = self.to_local(point)
        return bool(np.all(p >= lo) and np.all(p <= hi))

    def compartment_centre(self, index: int) -> np.ndarray:
        lo, hi = self.spec.compartment_bounds(index)
        return self.to_world((lo + hi) / 2)

    def approach_disc(self, radius: float, across: float = 0.0) -> tuple[float, float, float]:
        """(x, y, radius) of a disc on the table just in front of the opening, `across` from its middle, which
        a hand carrying an object in passes over: scenes keep other objects out of it."""
        front = self.to_world([-self.spec.outer_depth / 2, across, 0.0])
        x, y = front[:2] - radius * self.inward[:2]
        return float(x), float(y), radius

    def insertion(self, index: int, held_corners, depth: float, across: float = 0.0, clearance: float = 0.01,
                  standoff: float = 0.02) -> tuple[np.ndarray, np.ndarray]:
        """Where to hold the grasp link to put an object into compartment `index`: (outside, inside)
        positions along the inward direction. `held_corners` are the corners of the held object relative to
        the grasp link, expressed in world axes, at the orientation the hand will keep while inserting.
        Inside, the object's centre is `depth` behind the opening and `across` from the middle along
        `lateral`, its lowest corner `clearance` above the floor; outside, its front is `standoff` before
        the opening."""
        lo, _ = self.spec.compartment_bounds(index)
        local = np.asarray(held_corners) @ self.rotation  # unit axes: x inward, z up
        centre = (local.min(axis=0) + local.max(axis=0)) / 2
        inside_local = np.array([lo[0] + depth - centre[0], across - centre[1],
                                 lo[2] + clearance - local[:, 2].min()])
        outside_local = inside_local.copy()
        outside_local[0] = lo[0] - standoff - local[:, 0].max()
        return self.to_world(outside_local), self.to_world(inside_local)


def box_corners(half_extents, position, quaternion) -> np.ndarray:
    """The 8 corners (8, 3) of a box with the given half extents and pose."""
    signs = np.array(np.meshgrid([-1, 1], [-1, 1], [-1, 1], indexing="ij")).reshape(3, -1).T
    return (signs * np.asarray(half_extents)) @ matrix_from_quat(quaternion).T + np.asarray(position)
