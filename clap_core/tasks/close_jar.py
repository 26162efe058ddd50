"""close_jar: put the lid on the jar of the named colour and twist it shut.

The carry-seat-twist keyframes are shared with light_bulb_in, which screws a bulb into a socket the
same way."""

from __future__ import annotations

import numpy as np

from ..sim.assets import load_urdf
from ..sim.assets.jar import JarGeometry, LidGeometry, jar_urdf, lid_urdf
from ..sim.transforms import matrix_from_quat, quat_from_matrix, quat_from_yaw, rot_z, top_down_quat
from ..sim.world import World
from .base import Keyframe, LanguagePlan, Task
from .colors import palette, rgba
from .registry import register
from .scene import sample_positions
from .skills import Objects, keyframe, pick, up

UNSEEN = ("green", "blue")  # L2 colours of this task: never distractors
JAR = JarGeometry()
LID = LidGeometry()
LID_RGBA = (0.25, 0.25, 0.28, 1.0)
# Room around the lid for the hand (about 21 cm across), which comes down below the jars' rims to the knob.
HAND_CLEARANCE = 0.11
TWIST = -np.pi / 2  # a quarter turn clockwise seen from above, the way a right-hand thread closes
CENTRE_TOLERANCE = 0.015
HEIGHT_TOLERANCE = 0.01
MAX_TILT = np.deg2rad(10)
# Grasp round parts (knob, glass) half a twist the other way, so the wrist turns symmetrically about neutral.
TWIST_GRASP = top_down_quat(-TWIST / 2)


def point_of(world: World, body: int | str, local) -> np.ndarray:
    """World position of a point given in a body's frame."""
    pos, quat = world.pose(body)
    return pos + matrix_from_quat(quat) @ np.asarray(local)


def upright(world: World, body: str) -> bool:
    return matrix_from_quat(world.pose(body)[1])[2, 2] > np.cos(MAX_TILT)


def seated(world: World, body: str, local, seat, robot_holds: bool) -> bool:
    """Whether a released, upright body has its point `local` at `seat` (centred and at the seat's height)."""
    point = point_of(world, body, local)
    return (not robot_holds and upright(world, body)
            and float(np.linalg.norm(point[:2] - seat[:2])) < CENTRE_TOLERANCE
            and abs(float(point[2] - seat[2])) < HEIGHT_TOLERANCE)


def seat_and_twist(env, body: str, held_point, seat, steps: tuple[str, str, str, str], objects: Objects,
                   approach: float = 0.06, retreat: float = 0.10) -> list[Keyframe]:
    """Keyframes for a held body: carry it above `seat` and lower it until its point `held_point` (body
    frame) is there, twist it about the vertical through the seat, let go and back off.
    Planned from where the body actually sits in the hand, so that a slightly off-centre grasp is
    compensated."""
    carry, lower, twist, release = steps
    hand_pos, hand_quat = env.robot.grasp_pose()
    offset = hand_pos - point_of(env.world, body, held_point)
    seat = np.asarray(seat, dtype=np.float64)
    down = seat + offset
    turn = rot_z(TWIST)
    turned_pos = seat + turn @ (down - seat)
    turned_quat = quat_from_matrix(turn @ matrix_from_quat(hand_quat))
    return [
        keyframe(up(down, approach), hand_quat, False, carry, objects),
        keyframe(down, hand_quat, False, lower, objects, ignore_collisions=True),
        keyframe(turned_pos, turned_quat, False, twist, objects, ignore_collisions=True),
        keyframe(turned_pos, turned_quat, True, release, objects, ignore_collisions=True),
        keyframe(up(turned_pos, retreat), turned_quat, True, release, objects, ignore_collisions=True),
    ]


@register
class CloseJar(Task):
    name = "close_jar"
    # training variations first, then the L2 ones (UNSEEN): a bare task name means a training one
    variations = {15: "azure", 16: "violet", 3: "green", 4: "blue"}

    def instructions(self):
        c = self.param
        return [f"close the {c} jar", f"screw the lid on the {c} jar", f"put the lid on the {c} jar and twist it",
                f"cap the {c} jar with the lid", f"close the {c} jar with the lid on the table"]

    def plan(self):
        c = self.param
        return LanguagePlan(((
            "move above the lid", "grasp the lid", "lift the lid", f"move the lid above the {c} jar",
            f"put the lid on the {c} jar", f"twist the lid on the {c} jar", "release the lid",
        ),))

    def build(self, env, rng):
        world = env.world
        distractor = rng.choice(palette({self.param, *UNSEEN}))
        jar_spot, distractor_spot, lid_spot = sample_positions(rng, [JAR.radius, JAR.radius, HAND_CLEARANCE],
                                                               margin=0.04)
        for name, colour, spot in (("jar", self.param, jar_spot), ("distractor_jar", distractor, distractor_spot)):
            body = load_urdf(world, jar_urdf(rgba(colour), JAR), tuple(spot + [0, 0, JAR.height / 2]))
            world.add(name, body, f"{colour} jar")
        lid = load_urdf(world, lid_urdf(LID_RGBA, JAR, LID), tuple(lid_spot + [0, 0, LID.height / 2]),
                        tuple(quat_from_yaw(rng.uniform(-np.pi, np.pi))))
        world.add("lid", lid)

    def success(self, env):
        world = env.world
        return upright(world, "jar") and seated(world, "lid", LID.disc_bottom(), point_of(world, "jar", JAR.rim),
                                                env.robot.attachment is not None)

    def expert(self, env):
        world, c = env.world, self.param
        rim = point_of(world, "jar", JAR.rim)
        knob = point_of(world, "lid", LID.knob_grasp())
        objects = {"lid": knob, f"{c} jar": rim}
        reach, grasp, lift, *place = self.plan().steps
        yield from pick(knob, TWIST_GRASP, (reach, grasp, lift), objects, approach=0.08)
        yield from seat_and_twist(env, "lid", LID.disc_bottom(), rim, tuple(place), objects)
