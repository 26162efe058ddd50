"""A door in a frame, scaled to stand on the table: a leaf on a vertical hinge and a spring-return lever
handle whose latch holds the door shut until the lever is pushed down.

Door frame (the URDF base): x is the door's normal, the front face at x = 0 looks towards -x (the robot
when the door is not turned), y runs across the doorway, z is up from the table. The leaf opens towards
the front, by positive angles of its `hinge` joint. The latch is a cam on the lever's spindle behind the
leaf: at rest its foot reaches past the leaf's free edge behind the frame post, which stops the leaf;
pushing the lever down swings the foot back towards the hinge until it clears the post.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pybullet as pb

from ..transforms import quat_from_yaw
from ..world import World
from .urdf import Joint, Link, Rgba, Shape, link_index, load_urdf, urdf_text


LATCH_THICKNESS = 0.008  # x extent of the cam behind the leaf
LATCH_CLEARANCE = 0.001  # gap between the cam and the back of the leaf / post
LEVER_DAMPING = 0.005  # N m s/rad


@dataclass(frozen=True)
class DoorParams:
    """Sizes in metres. `hinge_side` is seen from the front (by the robot): "right" puts the hinge at -y."""

    leaf_width: float = 0.30
    leaf_height: float = 0.60
    leaf_thickness: float = 0.02
    hinge_side: str = "right"
    post_width: float = 0.035
    frame_proud: float = 0.01  # how far the frame stands out in front of the closed leaf
    lintel_height: float = 0.035
    sill_height: float = 0.02
    foot_depth: float = 0.16
    gap: float = 0.003  # between the leaf and the frame
    open_limit: float = np.radians(100.0)
    handle_height: float = 0.34  # spindle above the table: near the Panda's shoulder, where its wrist has room
    handle_inset: float = 0.045  # spindle from the leaf's free edge
    lever_length: float = 0.10
    lever_radius: float = 0.009  # a round bar, so that it can be pinched from any side
    lever_standoff: float = 0.07  # bar centre in front of the leaf: room for the top of the hand
    lever_grip: float = 0.065  # grasp point along the bar from the spindle
    lever_tip: str = "plain"  # "return": the bar's end bends back towards the leaf
    rose: str = "plate"  # the escutcheon behind the lever: a tall "plate" or a "round" rose
    lever_travel: float = np.radians(45.0)
    latch_arm: float = 0.04  # cam height above the spindle
    latch_overlap: float = 0.025  # how far the cam's foot reaches behind the post
    lever_spring_torque: float = 0.5  # N m, returns the released lever up
    frame_rgba: Rgba = (0.30, 0.20, 0.12, 1.0)
    leaf_rgba: Rgba = (0.90, 0.88, 0.82, 1.0)  # painted, to stand out from the wooden table
    handle_rgba: Rgba = (0.78, 0.78, 0.80, 1.0)

    def __post_init__(self):
        for name, value, choices in (("hinge_side", self.hinge_side, ("left", "right")),
                                     ("lever_tip", self.lever_tip, ("plain", "return")),
                                     ("rose", self.rose, ("plate", "round"))):
            if value not in choices:
                raise ValueError(f"{name} is one of {choices}, not {value!r}")

    @property
    def side(self) -> float:
        """+1 when the leaf runs from its hinge towards +y, -1 when mirrored."""
        return 1.0 if self.hinge_side == "right" else -1.0

    @property
    def leaf_bottom(self) -> float:
        return self.sill_height + self.gap

    @property
    def height(self) -> float:
        return self.leaf_bottom + self.leaf_height + self.gap + self.lintel_height

    @property
    def outer_width(self) -> float:
        return self.leaf_width + 2 * (self.gap + self.post_width)

    @property
    def lever_grasp_point(self) -> np.ndarray:
        """Where to hold the lever bar, in the lever link's frame."""
        return np.array([-self.lever_standoff, -self.side * self.lever_grip, 0.0])


def _mirror(params: DoorParams, xyz) -> tuple[float, float, float]:
    """A point of the right-hinged design in the door actually built (a reflection across y = 0)."""
    x, y, z = xyz
    return (x, params.side * y, z)


def _mirror_axis(params: DoorParams, axis) -> tuple[float, float, float]:
    """Rotation axes are pseudo-vectors: reflecting across y = 0 flips their x and z parts."""
    x, y, z = axis
    return (params.side * x, y, params.side * z)


def _box(params: DoorParams, size, xyz, rgba, collide: bool = True) -> Shape:
    return Shape("box", tuple(size), xyz=_mirror(params, xyz), rgba=rgba, collide=collide)


def _frame_link(p: DoorParams) -> Link:
    depth = p.leaf_thickness + p.frame_proud
    x = p.leaf_thickness - depth / 2
    post_y = p.leaf_width / 2 + p.gap + p.post_width / 2
    shapes = [
        _box(p, (depth, p.post_width, p.height), (x, y, p.height / 2), p.frame_rgba) for y in (-post_y, post_y)
    ] + [
        _box(p, (depth, p.outer_width, p.lintel_height), (x, 0, p.height - p.lintel_height / 2), p.frame_rgba),
        _box(p, (depth, p.leaf_width + 2 * p.gap, p.sill_height), (x, 0, p.sill_height / 2), p.frame_rgba),
    ] + [  # feet under the posts, lower than the leaf's bottom edge so that it swings over them
        _box(p, (p.foot_depth, p.post_width, p.sill_height * 0.75), (p.leaf_thickness / 2, y, p.sill_height * 0.375),
             p.frame_rgba) for y in (-post_y, post_y)
    ]
    knuckle = (0.007, 0.05)
    for z in (p.leaf_bottom + 0.06, p.leaf_bottom + p.leaf_height - 0.06):
        shapes.append(Shape("cylinder", knuckle, xyz=_mirror(p, (0.0, -p.leaf_width / 2, z)), rgba=p.handle_rgba,
                            collide=False))
    return Link("frame", shapes, mass=0.0)


def _leaf_link(p: DoorParams) -> Link:
    t, w, h = p.leaf_thickness, p.leaf_width, p.leaf_height
    spindle_y, spindle_z = w - p.handle_inset, p.handle_height - p.leaf_bottom
    if p.rose == "plate":
        rose = _box(p, (0.006, 0.035, 0.09), (-0.003, spindle_y, spindle_z - 0.01), p.handle_rgba)
    else:
        rose = Shape("cylinder", (0.025, 0.006), xyz=_mirror(p, (-0.003, spindle_y, spindle_z)),
                     rpy=(0.0, np.pi / 2, 0.0), rgba=p.handle_rgba)
    return Link("leaf", [_box(p, (t, w, h), (t / 2, w / 2, h / 2), p.leaf_rgba), rose], mass=1.0)


def _lever_link(p: DoorParams) -> Link:
    t, r = p.leaf_thickness, p.lever_radius
    back = t + LATCH_CLEARANCE + LATCH_THICKNESS
    cam_x = t + LATCH_CLEARANCE + LATCH_THICKNESS / 2
    foot_length = p.handle_inset + p.latch_overlap + 0.006
    shapes = [
        Shape("cylinder", (0.007, back + p.lever_standoff), xyz=((back - p.lever_standoff) / 2, 0.0, 0.0),
              rpy=(0.0, np.pi / 2, 0.0), rgba=p.handle_rgba),  # spindle through the leaf
        Shape("cylinder", (1.5 * r, 2 * r), xyz=(-p.lever_standoff, 0.0, 0.0), rpy=(0.0, np.pi / 2, 0.0),
              rgba=p.handle_rgba),  # hub
        Shape("cylinder", (r, p.lever_length), xyz=_mirror(p, (-p.lever_standoff, -p.lever_length / 2, 0.0)),
              rpy=(np.pi / 2, 0.0, 0.0), rgba=p.handle_rgba),  # the bar, towards the hinge
        _box(p, (LATCH_THICKNESS, 0.012, p.latch_arm), (cam_x, 0.0, p.latch_arm / 2), p.handle_rgba),
        _box(p, (LATCH_THICKNESS, foot_length, 0.012), (cam_x, foot_length / 2 - 0.006, p.latch_arm - 0.006),
             p.handle_rgba),
    ]
    if p.lever_tip == "return":  # a leg from the bar's end back to 12 mm short of the leaf: nothing to snag
        leg = p.lever_standoff - 0.012
        shapes.append(Shape("cylinder", (r, leg), xyz=_mirror(p, (-p.lever_standoff + leg / 2, -p.lever_length, 0.0)),
                            rpy=(0.0, np.pi / 2, 0.0), rgba=p.handle_rgba))
    return Link("lever", shapes, mass=0.05)


def door_urdf(params: DoorParams = DoorParams()) -> str:
    p = params
    hinge = Joint("hinge", "revolute", "frame", "leaf", xyz=_mirror(p, (0.0, -p.leaf_width / 2, p.leaf_bottom)),
                  axis=_mirror_axis(p, (0, 0, 1)), lower=0.0, upper=p.open_limit)
    lever = Joint("lever", "revolute", "leaf", "lever",
                  xyz=_mirror(p, (0.0, p.leaf_width - p.handle_inset, p.handle_height - p.leaf_bottom)),
                  axis=_mirror_axis(p, (1, 0, 0)), lower=0.0, upper=p.lever_travel)
    return urdf_text("door", [_frame_link(p), _leaf_link(p), _lever_link(p)], [hinge, lever])


@dataclass(frozen=True)
class Door:
    """A door loaded in a world: its body and the joint (= link) indices of the leaf and the lever."""

    body: int
    leaf: int
    lever: int
    params: DoorParams

    def angle(self, world: World) -> float:
        return world.joint_position(self.body, self.leaf)


def load_door(world: World, params: DoorParams, position, yaw: float) -> Door:
    """A fixed door frame standing at `position` (its foot centre on the table), its front turned by `yaw`
    from facing -x. The lever gets a weak position motor at rest, its return spring."""
    body = load_urdf(world, door_urdf(params), tuple(position), tuple(quat_from_yaw(yaw)), fixed=True,
                     self_collision=True)  # the latch works by the lever touching the frame
    door = Door(body, link_index(world, body, "leaf"), link_index(world, body, "lever"), params)
    pb.setJointMotorControl2(body, door.lever, pb.POSITION_CONTROL, targetPosition=0.0,
                             force=params.lever_spring_torque, positionGain=0.2, physicsClientId=world.client)
    # PyBullet applies joint damping explicitly: load_urdf's default on a lever this light (1e-4 kg m^2)
    # is unstable at 240 Hz and jams it wherever it is let go, instead of springing back.
    pb.changeDynamics(body, door.lever, jointDamping=LEVER_DAMPING, physicsClientId=world.client)
    return door
