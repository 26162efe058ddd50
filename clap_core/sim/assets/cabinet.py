"""A chest of drawers: a shelf-unit carcass with one drawer on a prismatic joint in every compartment.

Each drawer is one link (`drawer0` is the lowest) holding its front, tray and handle, so that a grasp on
the handle attaches to the drawer itself. Its joint `drawer<i>_slide` opens along local -x (towards the
robot at yaw 0), from 0 (closed) to `travel` metres. A drawer's frame has its origin at the centre of the
front's outer face and the carcass's axes: the tray lies along +x behind the front, the handle along -x.
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np
import pybullet as pb

from ..transforms import matrix_from_quat, quat_from_yaw
from ..world import TABLE_HEIGHT
from .shelves import ShelfSpec
from .urdf import Joint, Link, Rgba, Shape, link_index, load_urdf, urdf_text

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
    slide_friction: float = 0.5  # N, resisting a drawer's slide

    @property
    def travel(self) -> float:
        return self.travel_fraction * self.carcass.inner_depth

    @property
    def drawers(self) -> int:
        return len(self.carcass.compartment_heights)

    def tray_size(self, drawer: int) -> tuple[float, float, float]:
        """Outer depth, width and front height of a drawer: its compartment less the clearance."""
        c = self.carcass
        return c.inner_depth - 2 * GAP, c.inner_width - 2 * GAP, c.compartment_heights[drawer] - 2 * GAP

    def tray_interior(self, drawer: int) -> tuple[np.ndarray, np.ndarray]:
        """The volume a drawer holds (lo, hi corners, drawer frame): inside its walls, from the floor up to
        the top of its front."""
        depth, width, front_height = self.tray_size(drawer)
        t = self.tray_wall
        return (np.array([t, -width / 2 + t, -front_height / 2 + t]),
                np.array([depth - t, width / 2 - t, front_height / 2]))

    def drawer_shapes(self, drawer: int) -> list[Shape]:
        """Front, tray (floor, sides, back) and handle, in the drawer frame (centre of the front face)."""
        t = self.tray_wall
        depth, width, front_height = self.tray_size(drawer)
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
        links.append(Link(f"drawer{i}", spec.drawer_shapes(i), mass=0.4))
        joints.append(Joint(f"drawer{i}_slide", "prismatic", "carcass", f"drawer{i}",
                            xyz=(front + GAP, 0.0, float(c.floors[i]) + height / 2), axis=(-1.0, 0.0, 0.0),
                            lower=0.0, upper=spec.travel))
    return urdf_text("cabinet", links, joints)


# The training instance: three equal drawers with upright bar handles, so that the fingers close
# horizontally and the hand (21 cm across its fingers) stays clear of the neighbouring drawers.
CHEST_OF_DRAWERS = CabinetSpec(ShelfSpec(inner_width=0.32, inner_depth=0.26, compartment_heights=(0.11, 0.11, 0.11),
                                         wall=0.015, plinth=0.03, rgba=(0.45, 0.3, 0.2, 1.0)),
                               HandleSpec("vertical_bar", length=0.07))
# L3 instances. A wide white dresser on a tall base, its drawers deeper towards the floor, with long black
# level bars. The fingers close on a level bar up and down and the hand comes at it nearly level, which the
# Panda's wrist allows only this high above the table.
WIDE_CHEST = CabinetSpec(ShelfSpec(inner_width=0.44, inner_depth=0.24, compartment_heights=(0.16, 0.14, 0.10),
                                   wall=0.02, plinth=0.2, rgba=(0.92, 0.92, 0.9, 1.0),
                                   plinth_rgba=(0.3, 0.3, 0.32, 1.0)),
                         HandleSpec("horizontal_bar", length=0.14, thickness=0.014, standoff=0.045,
                                    rgba=(0.1, 0.1, 0.1, 1.0)),
                         front_rgba=(0.45, 0.6, 0.75, 1.0))
# A narrow, deep green nightstand on a tall plinth, with brass knobs on shallow pale-wood drawers.
NIGHTSTAND = CabinetSpec(ShelfSpec(inner_width=0.25, inner_depth=0.30, compartment_heights=(0.09, 0.09, 0.09),
                                   wall=0.012, plinth=0.09, rgba=(0.2, 0.38, 0.28, 1.0),
                                   plinth_rgba=(0.15, 0.25, 0.2, 1.0)),
                         HandleSpec("knob", thickness=0.012, standoff=0.035, rgba=(0.8, 0.65, 0.25, 1.0)),
                         travel_fraction=0.7, front_rgba=(0.85, 0.72, 0.52, 1.0))
# open_drawer_long's four-drawer chest: taller, light oak with dark steel bars. Its drawers are lower than the
# training ones so that the top one stays within easy reach.
TALL_CHEST = CabinetSpec(ShelfSpec(inner_width=0.34, inner_depth=0.26, compartment_heights=(0.10, 0.10, 0.10, 0.10),
                                   wall=0.015, plinth=0.03, rgba=(0.78, 0.62, 0.42, 1.0)),
                         HandleSpec("vertical_bar", length=0.06, rgba=(0.25, 0.25, 0.28, 1.0)),
                         front_rgba=(0.7, 0.52, 0.34, 1.0))
# put_items_in_drawer's chest: the training chest made wider, so that three items stand side by side in a
# drawer with room for the open fingers (7 cm either side of a held item's centre) between them, and deeper,
# so that an item goes down into the drawer with the wrist (10 cm around the hand's axis) clear of the
# handles above.
# Its drawers run stiffer, so that a brush of the arm's swinging past leaves an open one where it is.
LARGE_CHEST_OF_DRAWERS = CabinetSpec(replace(CHEST_OF_DRAWERS.carcass, inner_width=0.39, inner_depth=0.30),
                                     CHEST_OF_DRAWERS.handle, slide_friction=5.0)

class Cabinet:
    """A cabinet standing fixed on the table: its drawers' joints, frames and handle grasps in world
    coordinates."""

    def __init__(self, world, spec: CabinetSpec, xy, yaw: float, name: str = "cabinet"):
        self.world, self.spec, self.name = world, spec, name
        body = load_urdf(world, cabinet_urdf(spec), (xy[0], xy[1], TABLE_HEIGHT), tuple(quat_from_yaw(yaw)), fixed=True,
                         joint_friction=spec.slide_friction)
        self.body = world.add(name, body)
        self.links = [link_index(world, body, f"drawer{i}") for i in range(spec.drawers)]

    def opening(self, drawer: int) -> float:
        """How far the drawer is pulled out (metres), read from its joint."""
        return self.world.joint_position(self.body, self.links[drawer])  # a joint's index is its child link's

    def set_opening(self, drawer: int, opening: float) -> None:
        """Put the drawer `opening` metres out, at rest (scene set-up only)."""
        pb.resetJointState(self.body, self.links[drawer], opening, 0.0, physicsClientId=self.world.client)

    def drawer_frame(self, drawer: int) -> tuple[np.ndarray, np.ndarray]:
        """Origin and rotation matrix of the drawer's frame in the world."""
        pos, quat = self.world.pose(self.body, self.links[drawer])
        return pos, matrix_from_quat(quat)

    def drawer_to_world(self, drawer: int, points) -> np.ndarray:
        origin, rot = self.drawer_frame(drawer)
        return np.asarray(points, dtype=np.float64) @ rot.T + origin

    def drawer_contains(self, drawer: int, point) -> bool:
        """Whether a world point lies in the volume the drawer holds."""
        origin, rot = self.drawer_frame(drawer)
        local = (np.asarray(point, dtype=np.float64) - origin) @ rot
        lo, hi = self.spec.tray_interior(drawer)
        return bool(np.all(local >= lo) and np.all(local <= hi))

    def handle(self, drawer: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """The centre of the drawer's grip, the direction that pulls it open and the fingers' closing axis."""
        origin, rot = self.drawer_frame(drawer)
        grip = origin + rot @ np.array([-self.spec.handle.standoff, 0.0, 0.0])
        return grip, -rot[:, 0], rot @ self.spec.handle.closing_axis

    def keep_out_discs(self, reach: float, margin: float = 0.0,
                       spacing: float = 0.05) -> list[tuple[float, float, float]]:
        """(x, y, r) discs covering the cabinet's footprint on the table and the strip `reach` deep before it,
        where the drawers slide out and the hand pulls them, `margin` wider all round: scenes keep other
        objects out of them."""
        origin, rot = self.drawer_frame(0)
        c = self.spec.carcass
        # a grid of disc centres over the rectangle (drawer-frame x: negative outwards, y across); discs of
        # radius spacing/sqrt(2) cover the squares between their centres
        outward = np.arange(-reach - margin, c.outer_depth + margin + spacing, spacing)
        half_width = c.outer_width / 2 + margin
        across = np.arange(-half_width, half_width + spacing, spacing)
        grid = np.stack(np.meshgrid(outward, across, indexing="ij"), axis=-1).reshape(-1, 2)
        centres = origin[:2] + grid @ rot[:2, :2].T
        radius = spacing / np.sqrt(2)
        return [(float(x), float(y), radius) for x, y in centres]
