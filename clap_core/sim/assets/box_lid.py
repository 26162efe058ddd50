"""An open-topped box with a lid on a horizontal hinge along its back edge, and a tab on the lid's front
edge to hold it by: a flat rectangular tongue or a round pull on a short neck.

Box frame (the URDF base): x is the box's depth with the front wall towards -x (the robot when the box
is not turned), z is up from the table, the origin is the centre of the bottom. The lid's `hinge` axis
runs along y over the back wall; positive angles lift the front edge.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..transforms import quat_from_yaw, rot_z
from ..world import World
from .urdf import Joint, Link, Rgba, Shape, link_index, load_urdf, urdf_text


@dataclass(frozen=True)
class BoxParams:
    """Sizes in metres: `size` is the body's outer depth (x), width (y) and height (z)."""

    size: tuple[float, float, float] = (0.20, 0.28, 0.13)
    wall: float = 0.01
    lid_thickness: float = 0.014
    lid_overhang: float = 0.006  # the lid's lip beyond the walls
    tab_size: tuple[float, float, float] = (0.065, 0.024, 0.012)  # protrusion (x), width (y), thickness (z)
    tab_shape: str = "flat"  # "round": a disc as wide as the tab, at its outer end
    open_limit: float = np.radians(150.0)  # a strap's stop, as RLBench's box: close_box starts from there
    body_rgba: Rgba = (0.30, 0.42, 0.55, 1.0)  # painted, to stand out from the wooden table
    lid_rgba: Rgba = (0.38, 0.50, 0.64, 1.0)
    tab_rgba: Rgba = (0.25, 0.25, 0.27, 1.0)

    def __post_init__(self):
        if self.tab_shape not in ("flat", "round"):
            raise ValueError(f"tab_shape is 'flat' or 'round', not {self.tab_shape!r}")

    @property
    def lid_depth(self) -> float:
        return self.size[0] + self.lid_overhang

    def tab_point(self, depth_from_tip: float) -> np.ndarray:
        """A point on the tab's mid-plane, `depth_from_tip` in from its outer end, in the lid link's frame."""
        return np.array([-(self.lid_depth + self.tab_size[0]) + depth_from_tip, 0.0, self.lid_thickness / 2])


def _body_link(p: BoxParams) -> Link:
    (d, w, h), t = p.size, p.wall
    shapes = [
        Shape("box", (d, w, t), xyz=(0, 0, t / 2), rgba=p.body_rgba),
        Shape("box", (t, w, h - t), xyz=(-(d - t) / 2, 0, (h + t) / 2), rgba=p.body_rgba),
        Shape("box", (t, w, h - t), xyz=((d - t) / 2, 0, (h + t) / 2), rgba=p.body_rgba),
    ] + [Shape("box", (d - 2 * t, t, h - t), xyz=(0, y, (h + t) / 2), rgba=p.body_rgba)
         for y in (-(w - t) / 2, (w - t) / 2)]
    for y in (-w / 3, w / 3):  # hinge knuckles along the back edge
        shapes.append(Shape("cylinder", (0.006, 0.05), xyz=(d / 2, y, h), rpy=(np.pi / 2, 0, 0), rgba=p.tab_rgba,
                            collide=False))
    return Link("box", shapes, mass=0.0)


def _lid_link(p: BoxParams) -> Link:
    (_, w, _), lt = p.size, p.lid_thickness
    tab_x, tab_w, tab_t = p.tab_size
    lid = Shape("box", (p.lid_depth, w + 2 * p.lid_overhang, lt), xyz=(-p.lid_depth / 2, 0, lt / 2), rgba=p.lid_rgba)
    if p.tab_shape == "flat":
        tab = [Shape("box", (tab_x, tab_w, tab_t), xyz=(-p.lid_depth - tab_x / 2, 0, lt / 2), rgba=p.tab_rgba)]
    else:
        radius = tab_w / 2
        disc_x = -(p.lid_depth + tab_x - radius)
        tab = [
            Shape("cylinder", (radius, tab_t), xyz=(disc_x, 0, lt / 2), rgba=p.tab_rgba),
            Shape("box", (tab_x - radius, tab_w / 2, tab_t), xyz=((disc_x - p.lid_depth) / 2, 0, lt / 2),
                  rgba=p.tab_rgba),  # the neck from the lid's edge to the disc's centre
        ]
    return Link("lid", [lid, *tab], mass=0.3)


def lidded_box_urdf(params: BoxParams = BoxParams()) -> str:
    d, _, h = params.size
    hinge = Joint("hinge", "revolute", "box", "lid", xyz=(d / 2, 0, h), axis=(0, 1, 0), lower=0.0,
                  upper=params.open_limit)
    return urdf_text("box_with_lid", [_body_link(params), _lid_link(params)], [hinge])


@dataclass(frozen=True)
class LiddedBox:
    """A box loaded in a world: its body, the joint (= link) index of the lid, and where it stands (its
    bottom centre and yaw: PyBullet's base pose is the inertial frame, not this)."""

    body: int
    lid: int
    params: BoxParams
    position: np.ndarray
    yaw: float

    def angle(self, world: World) -> float:
        return world.joint_position(self.body, self.lid)

    def to_world(self, point) -> np.ndarray:
        """A point given in the box frame, in the world."""
        return self.position + rot_z(self.yaw) @ np.asarray(point, dtype=np.float64)

    def footprint_contains(self, point) -> bool:
        """Whether a world point lies over the box's outline on the table."""
        x, y, _ = rot_z(self.yaw).T @ (np.asarray(point, dtype=np.float64) - self.position)
        depth, width, _ = self.params.size
        return abs(x) <= depth / 2 and abs(y) <= width / 2


def load_lidded_box(world: World, params: BoxParams, position, yaw: float) -> LiddedBox:
    """A fixed box standing at `position` (its bottom centre on the table), its front turned by `yaw` from
    facing -x, the lid closed."""
    body = load_urdf(world, lidded_box_urdf(params), tuple(position), tuple(quat_from_yaw(yaw)), fixed=True)
    return LiddedBox(body, link_index(world, body, "lid"), params, np.asarray(position, dtype=np.float64), yaw)
