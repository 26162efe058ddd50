"""open_door and open_door2: push the door's lever handle down to unlatch it, then pull the door open
around its hinge. `DoorTask` holds what the door tasks share (close_door reverses the motion).

Differs from RLBench: the door's yaw is drawn from +-20 degrees, not RLBench's +-45. At +-45 a few percent
of scenes fail (open_door 2 of 30, close_door scene 600000, open_door2 scene 0): the arm reaches the lever
on an IK branch whose redundant joints (j1, j3) drift to their limits along the pull's or push's Cartesian
chords, though a dry run of the expert on another branch had passed. The place is drawn from a region at
the back of the table rather than RLBench's whole workspace, redrawn (with the yaw) until the expert's
keyframes have motion plans, as RLBench redraws infeasible placements. Success needs 30 degrees open
(RLBench: 25)."""

from __future__ import annotations

from typing import ClassVar

import numpy as np

from ..sim.assets.door import Door, DoorParams, load_door
from ..sim.transforms import gripper_quat
from ..sim.world import TABLE_HEIGHT
from .base import Keyframe, LanguagePlan, Task
from .hinge_motion import arc_keyframes, grasp_part, place_feasibly, pose_on_link, revolute_axis
from .registry import register

OPEN_ANGLE = np.radians(30.0)  # success: the leaf turned at least this far
PULL_TO = np.radians(45.0)
PRESS_TO = np.radians(38.0)  # the latch clears the post from about 29 degrees
PRESS_STEP = np.radians(20.0)  # two moves: the grasp is 6.5 cm from the spindle, so the chords stray < 1 mm
# The gripper comes at the bar from the front and above, pitched down: a level approach this low would
# drive the Panda's wrist (joint 6) to its limit. The fingers pinch the round bar across its length.
GRASP_PITCH = np.radians(50.0)
GRASP_IN_LEVER = gripper_quat((np.cos(GRASP_PITCH), 0.0, -np.sin(GRASP_PITCH)),
                              (np.sin(GRASP_PITCH), 0.0, np.cos(GRASP_PITCH)))

# The instance open_door2 generalises to: wider and lower, hinged on the other side, a lower return lever
# on a round rose, other colours.
DOOR2 = DoorParams(leaf_width=0.36, leaf_height=0.50, leaf_thickness=0.025, hinge_side="left", post_width=0.045,
                   lintel_height=0.05, handle_height=0.30, lever_length=0.12, lever_radius=0.008,
                   lever_grip=0.07, lever_tip="return", rose="round",
                   frame_rgba=(0.92, 0.92, 0.90, 1.0), leaf_rgba=(0.16, 0.36, 0.30, 1.0),
                   handle_rgba=(0.72, 0.56, 0.22, 1.0))


class DoorTask(Task):
    """A door standing at the back of the table, turned towards the robot; the expert works it by its
    lever handle."""

    # the door's foot centre (x, y) between two corners: the leaf sweeps towards the robot
    placement: ClassVar[tuple[tuple[float, float], tuple[float, float]]] = ((0.42, -0.10), (0.50, 0.10))
    max_yaw: ClassVar[float] = np.radians(20.0)  # RLBench's: +-pi/4 (see the module's docstring)
    initial_angle: ClassVar[tuple[float, float]] = (0.0, 0.0)  # how far the leaf starts open, rad
    door: Door

    def build(self, env, rng):
        def load():
            self.door = self.load_placed_door(env, rng)
            return self.door.body, self.door.leaf

        place_feasibly(env, self, rng, "door", load, self.initial_angle)

    def load_placed_door(self, env, rng) -> Door:
        """This variation's door at a seeded place and yaw, shut."""
        (x0, y0), (x1, y1) = self.placement
        position = (rng.uniform(x0, x1), rng.uniform(y0, y1), TABLE_HEIGHT)
        return load_door(env.world, self.param, position, rng.uniform(-self.max_yaw, self.max_yaw))

    def _lever_grasp(self, env) -> tuple[np.ndarray, np.ndarray]:
        """The grasp pose on the lever bar, from the lever link's true pose."""
        return pose_on_link(env.world, self.door.body, self.door.lever, self.param.lever_grasp_point, GRASP_IN_LEVER)

    def _handle_objects(self, env) -> dict[str, np.ndarray]:
        return {"door handle": self._lever_grasp(env)[0]}

    def grasp_and_press_lever(self, env, steps: tuple[str, str, str]) -> list[Keyframe]:
        """Take the lever bar and turn it down until the latch is clear of the frame."""
        world, door = env.world, self.door
        reach, grasp, press = steps
        position, quat = self._lever_grasp(env)
        objects = self._handle_objects(env)
        lever_angle = world.joint_position(door.body, door.lever)
        return grasp_part(position, quat, (reach, grasp), objects) + arc_keyframes(
            revolute_axis(world, door.body, door.lever), position, quat, lever_angle, PRESS_TO, press, objects,
            max_step=PRESS_STEP)

    def swing_leaf(self, env, to_angle: float, step: str) -> list[Keyframe]:
        """Carry the held (pressed) lever, and the leaf with it, around the hinge to `to_angle`."""
        world, door = env.world, self.door
        position, quat = self._lever_grasp(env)
        return arc_keyframes(revolute_axis(world, door.body, door.leaf), position, quat, door.angle(world),
                             to_angle, step, self._handle_objects(env))


@register
class OpenDoor(DoorTask):
    name = "open_door"
    variations = {0: DoorParams(hinge_side="right")}

    def instructions(self):
        return ["open the door", "grip the handle and pull the door open", "unlatch the door and swing it open",
                "press the door handle down and pull the door towards you"]

    def plan(self):
        return LanguagePlan((("move in front of the door handle", "grasp the door handle",
                              "push the door handle down", "pull the door open"),))

    def success(self, env):
        return self.door.angle(env.world) > OPEN_ANGLE

    def expert(self, env):
        reach, grasp, press, pull = self.plan().steps
        yield from self.grasp_and_press_lever(env, (reach, grasp, press))
        yield from self.swing_leaf(env, PULL_TO, pull)


@register
class OpenDoor2(OpenDoor):
    """L3 new instance: the same task on a door of other size, hinge side, handle and colours."""

    name = "open_door2"
    variations = {0: DOOR2}
    placement = ((0.45, -0.10), (0.53, 0.10))  # back by half the wider leaf's extra sweep
