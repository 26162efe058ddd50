"""A chest of drawers: a shelf-unit carcass with one drawer on a prismatic joint in every compartment.

Each drawer is one link (`drawer0` is the lowest) holding its front, tray and handle, so that a grasp on
the handle attaches to the drawer itself. Its joint `drawer<i>_slide` opens along local -x (towards the
robot at yaw 0), from 0 (closed) to `travel` metres.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..transforms import matrix_from_quat, quat_from_yaw
from ..world import TABLE_HEIGHT
from .shelves import ShelfSpec
from .urdf import Joint, Link, Shape, link_index, load_urdf, urdf_text

Rgba = tuple[float, float, float, float]
GAP = 0.004  # clearance around a drawer front inside its compartment


@dataclass(frozen=True)
class HandleSpec:
    """`horizontal_bar` and `vertical_bar` stand off the front on two posts; a `knob` is a short round
    stem. `length` is the bar's length (a knob's stem length is `standoff`)."""

    kind: str = "horizontal_bar"
    length: float = 0.10
    thickness: float = 0.012
    standoff: float = 0.035  # from the drawer front to the centre of the grip
    rgba: Rgba = (0.75, 0.75, 0.78, 1.0)

    @property
    def closing_axis(self) -> np.ndarray:
        """The direction (drawer frame) the fingers close along: across the bar's thin side."""
        return np.array([0.0, 0.0, 1.0]) if self.kind == "horizontal_bar" else np.array([0.0, 1.0, 0.0])

    def shapes(self) -> list[Shape]:
        """In the drawer frame, whose origin is the centre of the drawer's front face."""
        t, s, rgba = self.thickness, self.standoff, self.rgba
        if self.kind == "knob":
            return [Shape("cylinder", (t, s), xyz=(-s / 2, 0, 0), rpy=(0, np.pi / 2, 0), rgba=rgba),
                    Shape("cylinder", (1.6 * t, t), xyz=(-s, 0, 0), rpy=(0, np.pi / 2, 0), rgba=rgba)]
        if self.kind not in ("horizontal_bar", "vertical_bar"):
            raise ValueError(f"unknown handle kind {self.kind!r}")
        along = np.array([0.0, 1.0, 0.0]) if self.kind == "horizontal_bar" else np.array([0.0, 0.0, 1.0])
        bar = Shape("box", tuple(np.where(along > 0, self.length, t)), xyz=(-s, 0, 0), rgba=rgba)
        post = s - t / 2  # from the front to the bar
        posts = [Shape("box", (post, t, t), xyz=tuple(np.array([-post / 2, 0, 0]) + side * 0.4 * self.length * along),
                       rgba=rgba) for side in (-1, 1)]
        return [bar, *posts]


@dataclass(frozen=True)
class CabinetSpec:
    carcass: ShelfSpec
    handle: HandleSpec = HandleSpec()
    travel_fraction: float = 0.8  # how far a drawer pulls out, as a fraction of its depth
    front_rgba: Rgba = (0.9, 0.88, 0.84, 1.0)
    tray_wall: float = 0.01

    @property
    def travel(self) -> float:
        return self.travel_fraction * self.carcass.inner_depth

    @property
    def drawers(self) -> int:
        return len(self.carcass.compartment_heights)

    def drawer_shapes(self, height: float) -> list[Shape]:
        """Front, tray (floor, sides, back) and handle, in the drawer frame (centre of the front face)."""
        c, t = self.carcass, self.tray_wall
        width, front_height = c.inner_width - 2 * GAP, height - 2 * GAP
        depth = c.inner_depth - 2 * GAP
        side_height = 0.6 * front_height
        z_low = -front_height / 2
        rgba, z_side = self.front_rgba, z_low + side_height / 2
        front = Shape("box", (t, width, front_height), xyz=(t / 2, 0, 0), rgba=rgba)
        tray = [
            Shape("box", (depth, width, t), xyz=(depth / 2, 0, z_low + t / 2), rgba=rgba),
            Shape("box", (t, width, side_height), xyz=(depth - t / 2, 0, z_side), rgba=rgba),
        ] + [Shape("box", (depth, t, side_height), xyz=(depth / 2, side * (width - t) / 2, z_side), rgba=rgba)
             for side in (-1, 1)]
        return [front, *tray, *self.handle.shapes()]


def drawer_names(count: int) -> tuple[str, ...]:
    """GemBench's names of the drawers, bottom to top."""
    names = {3: ("bottom", "middle", "top"), 4: ("bottom", "middle-bottom", "middle-top", "top")}
    if count not in names:
        raise ValueError(f"drawer names are defined for 3 or 4 drawers, not {count}")
    return names[count]


def cabinet_urdf(spec: CabinetSpec) -> str:
    c = spec.carcass
    links, joints = [Link("carcass", c.shapes(), mass=0.0)], []
    front = -c.outer_depth / 2
    for i, height in enumerate(c.compartment_heights):
        links.append(Link(f"drawer{i}", spec.drawer_shapes(height), mass=0.4))
        joints.append(Joint(f"drawer{i}_slide", "prismatic", "carcass", f"drawer{i}",
                            xyz=(front + GAP, 0.0, float(c.floors[i]) + height / 2), axis=(-1.0, 0.0, 0.0),
                            lower=0.0, upper=spec.travel))
    return urdf_text("cabinet", links, joints)


# The training instance: three equal drawers with upright bar handles, so that the fingers close
# horizontally and the hand (21 cm across its fingers) stays clear of the neighbouring drawers.
CHEST_OF_DRAWERS = CabinetSpec(ShelfSpec(inner_width=0.32, inner_depth=0.26, compartment_heights=(0.11, 0.11, 0.11),
                                         wall=0.015, plinth=0.03, rgba=(0.45, 0.3, 0.2, 1.0)),
                               HandleSpec("vertical_bar", length=0.07))


class Cabinet:
    """A cabinet standing fixed on the table: its drawers' joints and handle grasps in world coordinates."""

    def __init__(self, world, spec: CabinetSpec, xy, yaw: float, name: str = "cabinet"):
        self.world, self.spec, self.name = world, spec, name
        body = load_urdf(world, cabinet_urdf(spec), (xy[0], xy[1], TABLE_HEIGHT), tuple(quat_from_yaw(yaw)), fixed=True)
        self.body = world.add(name, body)
        self.links = [link_index(world, body, f"drawer{i}") for i in range(spec.drawers)]

    def opening(self, drawer: int) -> float:
        """How far the drawer is pulled out (metres), read from its joint."""
        return self.world.joint_position(self.body, self.links[drawer])  # a joint's index is its child link's

    def handle(self, drawer: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """The centre of the drawer's grip, the direction that pulls it open and the fingers' closing axis."""
        pos, quat = self.world.pose(self.body, self.links[drawer])
        rot = matrix_from_quat(quat)
        grip = pos + rot @ np.array([-self.spec.handle.standoff, 0.0, 0.0])
        return grip, -rot[:, 0], rot @ self.spec.handle.closing_axis
