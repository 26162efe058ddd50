"""open_door and open_door2: push the door's lever handle down to unlatch it, then pull the door open
around its hinge. `DoorTask` holds what the door tasks share (close_door reverses the motion).

The door's yaw is drawn from RLBench's +-45 degrees. Over that range the arm can take the lever on an IK
branch whose redundant joints (j1, j3) drift to their limits along the pull's or push's Cartesian chords,
and which branch the planner takes at the pre-grasp depends on its random IK seeds. So the expert plans
every pose from the scene as it stands (the dry run checks the poses it then moves through), takes the
finger roll that keeps the joints farthest from their limits along the whole arc from the pre-grasp of
several planner streams, and the door is redrawn unless that margin is comfortable. The redraws narrow
the yaws that occur on the side towards the hinge: over 60 seeds each, open_door's right-hinged door
stood at -25..41 degrees, open_door2's left-hinged one at -44..28, close_door's at -44..34.

Differs from RLBench: the place is drawn from a region at the back of the table rather than RLBench's
whole workspace, redrawn (with the yaw) until the expert's keyframes have motion plans, as RLBench redraws
infeasible placements. Success needs 30 degrees open (RLBench: 25)."""

from __future__ import annotations

from functools import partial
from typing import ClassVar

import numpy as np
import pybullet as pb

from ..sim.action import Action
from ..sim.assets.door import Door, DoorParams, load_door
from ..sim.motion import MotionPlanner
from ..sim.transforms import gripper_quat
from ..sim.world import TABLE_HEIGHT
from .base import LanguagePlan, Task
from .hinge_motion import (arc_angles, arc_poses, backed_off, carry_keyframes, grasp_part, joint_margin_along,
                           place_feasibly, pose_on_link, revolute_axis)
from .registry import register

OPEN_ANGLE = np.radians(30.0)  # success: the leaf turned at least this far
PULL_TO = np.radians(45.0)
PRESS_TO = np.radians(38.0)  # the latch clears the post from about 29 degrees
PRESS_STEP = np.radians(20.0)  # two moves: the grasp is 6.5 cm from the spindle, so the chords stray < 1 mm
# The gripper comes at the bar from the front and above, pitched down: a level approach this low would
# drive the Panda's wrist (joint 6) to its limit. The fingers pinch the round bar across its length, from
# either side: the two finger rolls about the approach.
GRASP_PITCH = np.radians(50.0)
# A door is redrawn unless its lever path keeps the arm's joints this far inside their limits at every
# keyframe: IK clips at a limit, and a path that touches one can leave the reachable space between keyframes.
MIN_JOINT_MARGIN = 0.05  # rad
PLANNER_STREAMS = 4  # pre-grasps, from as many planner streams, whose paths the margin covers
GRASP_APPROACH = np.array([np.cos(GRASP_PITCH), 0.0, -np.sin(GRASP_PITCH)])  # in the lever link's frame
GRASP_CLOSING = np.array([np.sin(GRASP_PITCH), 0.0, np.cos(GRASP_PITCH)])
GRASP_ROLLS = tuple(gripper_quat(GRASP_APPROACH, sign * GRASP_CLOSING) for sign in (1.0, -1.0))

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
    max_yaw: ClassVar[float] = np.radians(45.0)  # RLBench's base_rotation_bounds
    initial_angle: ClassVar[tuple[float, float]] = (0.0, 0.0)  # how far the leaf starts open, rad
    swing_to: ClassVar[float]  # where the expert carries the leaf, rad
    door: Door
    _cached_lever_plan: tuple | None = None  # (door, its _lever_plan_state, _best_lever_plan's answer)

    def build(self, env, rng):
        def load():
            self.door = self.load_placed_door(env, rng)
            return self.door.body, self.door.leaf

        place_feasibly(env, self, rng, "door", load, self.initial_angle,
                       lambda: self._lever_plan(env)[0] > MIN_JOINT_MARGIN)

    def load_placed_door(self, env, rng) -> Door:
        """This variation's door at a seeded place and yaw, shut."""
        (x0, y0), (x1, y1) = self.placement
        position = (rng.uniform(x0, x1), rng.uniform(y0, y1), TABLE_HEIGHT)
        return load_door(env.world, self.param, position, rng.uniform(-self.max_yaw, self.max_yaw))

    def _lever_grasp(self, env, grasp_in_lever: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """A grasp pose on the lever bar, from the lever link's true pose."""
        return pose_on_link(env.world, self.door.body, self.door.lever, self.param.lever_grasp_point, grasp_in_lever)

    def _handle_objects(self, env) -> dict[str, np.ndarray]:
        return {"door handle": self._lever_grasp(env, GRASP_ROLLS[0])[0]}

    def _lever_path(self, env, grasp_in_lever: np.ndarray):
        """The grasp on the lever bar, then the grasp's poses (positions, quaternions) while the lever turns
        down until the latch is clear of the frame, and while the leaf then turns to `swing_to`."""
        world, door = env.world, self.door
        position, quat = self._lever_grasp(env, grasp_in_lever)
        lever_angle = world.joint_position(door.body, door.lever)
        pressed = arc_poses(revolute_axis(world, door.body, door.lever), position, quat,
                            arc_angles(lever_angle, PRESS_TO, PRESS_STEP) - lever_angle)
        leaf_angle = door.angle(world)
        swung = arc_poses(revolute_axis(world, door.body, door.leaf), pressed[0][-1], pressed[1][-1],
                          arc_angles(leaf_angle, self.swing_to) - leaf_angle)
        return (position, quat), pressed, swung

    def _lever_plan(self, env):
        """Of the two finger rolls' lever paths, the one that keeps the arm's joints farthest from their
        limits from the pre-grasp through the whole swing, with that margin (-inf: not followable). The
        arm is redundant, and where the planner takes the pre-grasp depends on its random IK seeds, so the
        margin is the least over the pre-grasps of several planner streams: a branch whose redundant joints
        run into their limits along the swing's chords shows up on one of them. Kept for the scene as it
        stands: `place_feasibly`'s check and each of its dry runs ask for it on the same scene, and it is
        most of a reset's time."""
        state = self._lever_plan_state(env)
        cached = self._cached_lever_plan
        if cached is None or cached[0] is not self.door or cached[1] != state:
            cached = self._cached_lever_plan = (self.door, state, self._best_lever_plan(env))
        return cached[2]

    def _lever_plan_state(self, env) -> bytes:
        """All a lever plan depends on: the robot's joints and gripper state, the door's pose and joints (its
        streams' planners are seeded alike every time)."""
        world, robot, c = env.world, env.robot, env.world.client

        def joints(body: int) -> list[float]:
            return [s[0] for s in pb.getJointStates(body, range(pb.getNumJoints(body, physicsClientId=c)),
                                                    physicsClientId=c)]

        return np.concatenate([joints(robot.id), [robot.gripper_open, robot.attachment is None],
                               *world.pose(self.door.body), joints(self.door.body)]).tobytes()

    def _best_lever_plan(self, env):
        best_margin, best_path = -np.inf, None
        for path in map(partial(self._lever_path, env), GRASP_ROLLS):
            margin = self._lever_margin(env, path, best_margin)
            if best_path is None or margin > best_margin:  # the first roll wins ties
                best_margin, best_path = margin, path
        return best_margin, best_path

    def _lever_margin(self, env, path, to_beat: float) -> float:
        """The least joint margin along a lever path over the pre-grasps of the planner streams, or, as soon
        as it is known not to exceed `to_beat`, an upper bound of it that does not either."""
        robot = env.robot
        (position, quat), pressed, swung = path
        pre_grasp = backed_off(position, quat)
        poses = [pre_grasp, position, *pressed[0], *swung[0]], [quat, quat, *pressed[1], *swung[1]]
        least, margins = np.inf, {}  # streams often reach the same pre-grasp configuration: its margin once
        for stream in range(PLANNER_STREAMS):
            planner = MotionPlanner(env.world, robot, env.config.motion, np.random.default_rng(stream))
            plan, _ = planner.plan(Action(tuple(pre_grasp), tuple(quat), True), shortcut=False)
            if plan is None:
                return -np.inf
            goal = plan[-1]
            key = goal.tobytes()
            if key not in margins:
                margins[key] = joint_margin_along(robot, *poses, first=goal)
            least = min(least, margins[key])
            if least <= to_beat:
                break
        return least

    def work_lever(self, env, steps: tuple[str, str, str, str]):
        """Take the lever bar, turn it down until the latch is clear of the frame, and carry it, and the
        leaf with it, around the hinge to `swing_to`; returns the last grasp pose. Every pose is planned
        from the scene as it stands, so the dry run of `place_feasibly` checks the very poses the expert
        then moves through."""
        reach, grasp, press, swing = steps
        (position, quat), pressed, swung = self._lever_plan(env)[1]
        yield from grasp_part(position, quat, (reach, grasp), self._handle_objects(env))
        yield from carry_keyframes(*pressed, press, self._handle_objects(env))
        yield from carry_keyframes(*swung, swing, self._handle_objects(env))
        return swung[0][-1], swung[1][-1]


@register
class OpenDoor(DoorTask):
    name = "open_door"
    variations = {0: DoorParams(hinge_side="right")}
    swing_to = PULL_TO

    def instructions(self):
        return ["open the door", "grip the handle and pull the door open", "unlatch the door and swing it open",
                "press the door handle down and pull the door towards you"]

    def plan(self):
        return LanguagePlan((("move in front of the door handle", "grasp the door handle",
                              "push the door handle down", "pull the door open"),))

    def success(self, env):
        return self.door.angle(env.world) > OPEN_ANGLE

    def expert(self, env):
        yield from self.work_lever(env, self.plan().steps)


@register
class OpenDoor2(OpenDoor):
    """L3 new instance: the same task on a door of other size, hinge side, handle and colours."""

    name = "open_door2"
    variations = {0: DOOR2}
    placement = ((0.45, -0.10), (0.53, 0.10))  # back by half the wider leaf's extra sweep
