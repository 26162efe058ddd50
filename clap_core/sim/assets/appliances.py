"""Articulated appliances generated from parameters: cabinets with a door on a vertical hinge (fridges,
microwaves) and laptops with a lid on a horizontal hinge.

Appliance frame (the URDF base): the front looks towards -x (the robot, when the appliance is not
turned), y runs across the front, z is up from the table, the origin is the middle of the footprint on
the table. Every moving part opens by positive angles of its revolute joint from 0 (closed); the lower
joint limit 0 is what stops a door from swinging past closed.

Each generator returns an `Appliance`: the URDF text, a `HingedPanel` that describes the moving part
in its own link frame, which is all an expert needs to push it shut or lift it by its edge, and the
`Grip` on its handle, where a gripper takes hold of it to pull it open.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from .urdf import Joint, Link, Rgba, Shape, urdf_text

Vec3 = tuple[float, float, float]

DOOR_GAP = 0.003  # between a door and the body around it
# The Panda's palm is 3.5 cm above its grasp point: grasped this far below an upright handle's upper end,
# a hand coming from above passes over the end.
GRIP_FROM_UPPER_END = 0.035
LEVEL_CYLINDER = (np.pi / 2, 0.0, 0.0)  # rpy that turns a cylinder's axis from z onto y


@dataclass(frozen=True)
class HingedPanel:
    """A door or lid in its link frame, whose origin lies on the hinge axis. The panel reaches `length`
    from the hinge along `span` (to its free edge) and `width` along `hinge_line` (centred on `centre`);
    its outer face, the one seen when it is closed, lies `thickness` from the hinge plane along `outward`."""

    link: str
    axis: Vec3  # joint axis: positive angles open the panel
    span: Vec3
    outward: Vec3
    hinge_line: Vec3
    centre: Vec3
    length: float
    width: float
    thickness: float
    open_limit: float

    def outer_point(self, from_hinge: float, along_hinge: float = 0.0, standoff: float = 0.0) -> np.ndarray:
        """A point in the link frame, `from_hinge` m towards the free edge and `along_hinge` m from the
        panel's middle along the hinge line, `standoff` m outside the outer face."""
        return (np.asarray(self.centre) + from_hinge * np.asarray(self.span) + along_hinge * np.asarray(self.hinge_line)
                + (self.thickness + standoff) * np.asarray(self.outward))


@dataclass(frozen=True)
class Grip:
    """Where a gripper takes hold of a hinged part, in the frame of link `link`: the grasp point, the
    direction the fingers point (`approach`) and the direction they close along (`closing`)."""

    link: str
    point: Vec3
    approach: Vec3
    closing: Vec3


@dataclass(frozen=True)
class Appliance:
    name: str
    urdf: str
    panel: HingedPanel
    size: Vec3  # outer extents of the closed appliance (x, y, z)
    grip: Grip | None  # None: no handle; the part is pushed, or lifted by its edge


# --------------------------------------------------------------------------- cabinets with a door


@dataclass(frozen=True)
class Handle:
    """A grip on the outer face of a door or lid, upright (along the link's z) or `level` (along its y).
    "bar": a rod on two posts that fingers can close around; "block": a solid pull fixed flat on the face.
    Its link's origin is the grip's centre; the face it is fixed to lies on its +x side."""

    shape: str = "bar"
    level: bool = False
    length: float = 0.16
    thickness: float = 0.016  # rod diameter, or block width across the door
    standoff: float = 0.03  # from the door face to the rod
    from_free_edge: float = 0.035  # rod centre from the door's free edge
    height: float = 0.5  # rod centre as a fraction of the door height
    rgba: Rgba = (0.35, 0.35, 0.38, 1.0)

    def grip(self) -> Grip:
        """Fingers pointing at the face and closing across the grip; on an upright grip near its upper end,
        so that a hand coming from above stays clear of the upper post."""
        if self.level:
            return Grip("handle", (0.0, 0.0, 0.0), (1.0, 0.0, 0.0), (0.0, 0.0, 1.0))
        return Grip("handle", (0.0, 0.0, self.length / 2 - GRIP_FROM_UPPER_END), (1.0, 0.0, 0.0), (0.0, 1.0, 0.0))


@dataclass(frozen=True)
class HingedBoxParams:
    """A box open at the front with a door on a vertical hinge. The door covers `door_fraction` of the
    front width from the hinge side; the rest is a solid control panel (a microwave's). Sizes in metres;
    `hinge_side` is seen from the front (by the robot): "left" puts the hinge at +y."""

    name: str
    size: Vec3 = (0.28, 0.32, 0.46)  # depth (x), width (y), height (z)
    wall: float = 0.02
    hinge_side: str = "left"
    door_fraction: float = 1.0
    door_thickness: float = 0.025
    shelves: int = 0
    window: float = 0.0  # fraction of the door covered by a dark glass pane (0: none)
    buttons: int = 0  # on the control panel
    handle: Handle = field(default_factory=Handle)
    body_rgba: Rgba = (0.92, 0.92, 0.94, 1.0)
    door_rgba: Rgba = (0.88, 0.89, 0.91, 1.0)
    inside_rgba: Rgba = (0.80, 0.86, 0.90, 1.0)
    panel_rgba: Rgba = (0.15, 0.15, 0.17, 1.0)
    open_limit: float = np.radians(110.0)
    body_mass: float = 5.0
    door_mass: float = 0.8


FRIDGE = HingedBoxParams(
    name="fridge", size=(0.26, 0.30, 0.45), hinge_side="left", shelves=2,
    handle=Handle("bar", length=0.18, from_free_edge=0.035, height=0.55),
)

MICROWAVE = HingedBoxParams(
    name="microwave", size=(0.26, 0.38, 0.21), wall=0.015, hinge_side="left", door_fraction=0.74,
    door_thickness=0.02, window=0.6, buttons=4,
    handle=Handle("bar", length=0.12, thickness=0.014, standoff=0.025, from_free_edge=0.03, height=0.5,
                  rgba=(0.75, 0.75, 0.78, 1.0)),
    body_rgba=(0.18, 0.18, 0.2, 1.0), door_rgba=(0.25, 0.25, 0.28, 1.0), inside_rgba=(0.85, 0.85, 0.8, 1.0),
    panel_rgba=(0.1, 0.1, 0.12, 1.0), open_limit=np.radians(105.0), door_mass=0.4,
)

# New instances (L3): other sizes, hinge side, handle shape and place, colours.
FRIDGE2 = HingedBoxParams(
    name="fridge", size=(0.30, 0.34, 0.40), hinge_side="right", door_thickness=0.03, shelves=3,
    handle=Handle("bar", level=True, length=0.14, thickness=0.018, standoff=0.035, from_free_edge=0.11, height=0.85,
                  rgba=(0.82, 0.82, 0.85, 1.0)),
    body_rgba=(0.62, 0.13, 0.11, 1.0), door_rgba=(0.70, 0.15, 0.12, 1.0), inside_rgba=(0.93, 0.92, 0.86, 1.0),
)

MICROWAVE2 = HingedBoxParams(
    name="microwave", size=(0.30, 0.44, 0.24), wall=0.015, hinge_side="left", door_fraction=0.8,
    door_thickness=0.022, window=0.5, buttons=6,
    handle=Handle("block", length=0.17, thickness=0.02, standoff=0.02, from_free_edge=0.028, height=0.5,
                  rgba=(0.22, 0.22, 0.24, 1.0)),
    body_rgba=(0.94, 0.94, 0.92, 1.0), door_rgba=(0.90, 0.90, 0.89, 1.0), inside_rgba=(0.82, 0.80, 0.74, 1.0),
    panel_rgba=(0.32, 0.34, 0.36, 1.0), open_limit=np.radians(105.0), door_mass=0.5,
)


def handle_link(handle: Handle) -> Link:
    """The grip in its own link, origin at the grip's centre, posts reaching back (+x) to the face."""
    along = np.array([0.0, 1.0, 0.0]) if handle.level else np.array([0.0, 0.0, 1.0])
    rod_rpy = LEVEL_CYLINDER if handle.level else (0.0, 0.0, 0.0)

    def extents(depth: float, across: float, length: float) -> Vec3:
        return (depth, length, across) if handle.level else (depth, across, length)

    if handle.shape == "bar":
        post = handle.thickness * 0.7
        post_offset = handle.length / 2 - post
        posts = [Shape("box", extents(handle.standoff, post, post),
                       xyz=tuple(np.array([(handle.thickness + handle.standoff) / 2, 0, 0]) + k * post_offset * along),
                       rgba=handle.rgba) for k in (-1, 1)]
        grip = Shape("cylinder", (handle.thickness / 2, handle.length), rpy=rod_rpy, rgba=handle.rgba)
        return Link("handle", [grip, *posts], 0.05)
    if handle.shape == "block":
        depth = handle.standoff + handle.thickness
        grip = Shape("box", extents(depth, handle.thickness, handle.length),
                     xyz=(depth / 2 - handle.thickness / 2, 0, 0), rgba=handle.rgba)
        return Link("handle", [grip], 0.05)
    raise ValueError(f"unknown handle shape {handle.shape!r}; choose bar or block")


def hinged_box(p: HingedBoxParams) -> Appliance:
    """Body (base link), door (link `door`, joint `hinge`) and handle (link `handle`, fixed to the door)."""
    if p.hinge_side not in ("left", "right"):
        raise ValueError(f"hinge_side is left or right, not {p.hinge_side!r}")
    depth, width, height = p.size
    w, s = p.wall, (1.0 if p.hinge_side == "left" else -1.0)  # s: the hinge's side of y
    front = -depth / 2
    opening = width * p.door_fraction  # of the front, from the hinge side
    panel_width = width - opening

    # body: walls around the cavity behind the door, a solid control panel beside it
    cavity_y = s * (width / 2 - opening / 2)
    body = [
        Shape("box", (w, opening, height), xyz=(depth / 2 - w / 2, cavity_y, height / 2), rgba=p.body_rgba),
        Shape("box", (depth, opening, w), xyz=(0, cavity_y, w / 2), rgba=p.body_rgba),
        Shape("box", (depth, opening, w), xyz=(0, cavity_y, height - w / 2), rgba=p.body_rgba),
        Shape("box", (depth, w, height), xyz=(0, s * (width / 2 - w / 2), height / 2), rgba=p.body_rgba),
    ]
    if panel_width > 0:
        panel_y = -s * (width / 2 - panel_width / 2)
        body.append(Shape("box", (depth, panel_width, height), xyz=(0, panel_y, height / 2), rgba=p.body_rgba))
        body.append(Shape("box", (0.002, panel_width - 2 * w, height - 2 * w), xyz=(front - 0.001, panel_y, height / 2),
                          rgba=p.panel_rgba, collide=False))
        for k in range(p.buttons):
            z = height * (0.75 - 0.5 * k / max(1, p.buttons - 1))
            body.append(Shape("box", (0.004, panel_width * 0.45, 0.012), xyz=(front - 0.002, panel_y, z),
                              rgba=(0.7, 0.7, 0.72, 1.0), collide=False))
    else:  # no panel: the cavity is closed by a wall on that side too
        body.append(Shape("box", (depth, w, height), xyz=(0, -s * (width / 2 - w / 2), height / 2), rgba=p.body_rgba))
    # shelves span the cavity between its side walls (or a wall and the control panel), set back from the door
    inner_width = opening - (2 * w if panel_width == 0 else w)
    inner_y = cavity_y - (0 if panel_width == 0 else s * w / 2)
    for k in range(1, p.shelves + 1):
        body.append(Shape("box", (depth - w - 0.02, inner_width, 0.008),
                          xyz=((0.02 - w) / 2, inner_y, height * k / (p.shelves + 1)), rgba=p.inside_rgba))

    # door: link frame on the hinge line (front face of the body, hinge-side edge, bottom of the door)
    door_width, door_height, t = opening - DOOR_GAP, height - 2 * DOOR_GAP, p.door_thickness
    door = [Shape("box", (t, door_width, door_height), xyz=(-t / 2, -s * door_width / 2, door_height / 2),
                  rgba=p.door_rgba)]
    if p.window > 0:  # centred a little towards the hinge, clear of the handle
        door.append(Shape("box", (0.002, door_width * p.window, door_height * p.window),
                          xyz=(-t - 0.001, -s * door_width * 0.45, door_height / 2), rgba=(0.05, 0.07, 0.09, 1.0),
                          collide=False))
    h = p.handle
    handle_xyz = (-t - h.standoff - h.thickness / 2, -s * (door_width - h.from_free_edge), door_height * h.height)
    joints = [
        Joint("hinge", "revolute", "base", "door", xyz=(front, s * width / 2, DOOR_GAP), axis=(0, 0, -s),
              lower=0.0, upper=p.open_limit),
        Joint("handle_mount", "fixed", "door", "handle", xyz=handle_xyz),
    ]
    links = [Link("base", body, p.body_mass), Link("door", door, p.door_mass), handle_link(h)]
    panel = HingedPanel("door", axis=(0, 0, -s), span=(0, -s, 0), outward=(-1, 0, 0), hinge_line=(0, 0, 1),
                        centre=(0, 0, door_height / 2), length=door_width, width=door_height, thickness=t,
                        open_limit=p.open_limit)
    return Appliance(p.name, urdf_text(p.name, links, joints), panel, (depth + t, width, height), h.grip())


# --------------------------------------------------------------------------- laptops


@dataclass(frozen=True)
class LaptopParams:
    """A base slab with a keyboard and a lid hinged along its back edge, optionally raised on a stand;
    sizes in metres. The lid's `lip` overhangs the base's front edge, as laptop lids do where a finger
    lifts them."""

    name: str = "laptop"
    size: tuple[float, float] = (0.22, 0.32)  # base depth (x), width (y)
    base_thickness: float = 0.02
    lid_thickness: float = 0.01
    lip: float = 0.0
    stand_height: float = 0.0
    stand_inset: float = 0.015  # the base overhangs the stand by this much all round
    body_rgba: Rgba = (0.72, 0.73, 0.76, 1.0)
    keyboard_rgba: Rgba = (0.12, 0.12, 0.13, 1.0)
    screen_rgba: Rgba = (0.05, 0.08, 0.16, 1.0)
    stand_rgba: Rgba = (0.25, 0.25, 0.27, 1.0)
    open_limit: float = np.radians(125.0)
    base_mass: float = 1.2
    lid_mass: float = 0.3


# Closed fingertips lift the lid by its lip from below, pointing down towards the hinge; the stand (RLBench's
# laptop has a holder too) leaves them room under the lip above the table.
LAPTOP = LaptopParams(lip=0.024, stand_height=0.045)

LAPTOP2 = LaptopParams(
    size=(0.25, 0.36), base_thickness=0.016, lid_thickness=0.008,
    body_rgba=(0.16, 0.16, 0.18, 1.0), keyboard_rgba=(0.55, 0.55, 0.58, 1.0), screen_rgba=(0.02, 0.02, 0.03, 1.0),
    open_limit=np.radians(135.0),
)


def laptop(p: LaptopParams) -> Appliance:
    """Base (base link) with the keyboard towards the front (-x), lid (link `lid`, joint `hinge`) hinged on
    the back edge of the base's top face; closed, the lid lies on the base with its screen face down."""
    depth, width = p.size
    tb, tl, z0 = p.base_thickness, p.lid_thickness, p.stand_height
    base = [
        Shape("box", (depth, width, tb), xyz=(0, 0, z0 + tb / 2), rgba=p.body_rgba),
        Shape("box", (depth * 0.42, width * 0.86, 0.002), xyz=(depth * 0.08, 0, z0 + tb), rgba=p.keyboard_rgba,
              collide=False),  # keys
        Shape("box", (depth * 0.22, width * 0.3, 0.002), xyz=(-depth * 0.28, 0, z0 + tb), rgba=p.keyboard_rgba,
              collide=False),  # touchpad
    ]
    if z0 > 0:
        base.append(Shape("box", (depth - 2 * p.stand_inset, width - 2 * p.stand_inset, z0), xyz=(0, 0, z0 / 2),
                          rgba=p.stand_rgba))
    # without a lip the lid stops just short of the base's front edge
    lid_length = depth + p.lip if p.lip > 0 else depth - DOOR_GAP
    lid = [
        Shape("box", (lid_length, width, tl), xyz=(-lid_length / 2, 0, tl / 2), rgba=p.body_rgba),
        Shape("box", (depth * 0.88, width * 0.9, 0.002), xyz=(-depth / 2, 0, 0), rgba=p.screen_rgba,
              collide=False),
    ]
    joints = [Joint("hinge", "revolute", "base", "lid", xyz=(depth / 2, 0, z0 + tb), axis=(0, 1, 0), lower=0.0,
                    upper=p.open_limit)]
    links = [Link("base", base, p.base_mass), Link("lid", lid, p.lid_mass)]
    panel = HingedPanel("lid", axis=(0, 1, 0), span=(-1, 0, 0), outward=(0, 0, 1), hinge_line=(0, 1, 0),
                        centre=(0, 0, 0), length=lid_length, width=width, thickness=tl, open_limit=p.open_limit)
    return Appliance(p.name, urdf_text(p.name, links, joints), panel, (depth + p.lip, width, z0 + tb + tl),
                     grip=None)
