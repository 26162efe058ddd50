"""open_door: push the door's lever handle down to unlatch it, then pull the door open around its hinge."""

from __future__ import annotations

import numpy as np

from ..sim.assets.door import DoorParams, load_door
from ..sim.transforms import gripper_quat
from ..sim.world import TABLE_HEIGHT
from .base import LanguagePlan, Task
from .hinge_motion import arc_keyframes, grasp_part, pose_on_link, revolute_axis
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
PLACEMENT = ((0.42, -0.10), (0.50, 0.10))  # door foot centre: the leaf sweeps towards the robot
MAX_YAW = np.radians(20.0)


@register
class OpenDoor(Task):
    name = "open_door"
    variations = {0: DoorParams(hinge_side="right")}

    def instructions(self):
        return ["open the door", "grip the handle and pull the door open", "unlatch the door and swing it open",
                "press the door handle down and pull the door towards you"]

    def plan(self):
        return LanguagePlan((("move in front of the door handle", "grasp the door handle",
                              "push the door handle down", "pull the door open"),))

    def build(self, env, rng):
        (x0, y0), (x1, y1) = PLACEMENT
        position = (rng.uniform(x0, x1), rng.uniform(y0, y1), TABLE_HEIGHT)
        self.door = load_door(env.world, self.param, position, rng.uniform(-MAX_YAW, MAX_YAW))
        env.world.add("door", self.door.body)

    def success(self, env):
        return self.door.angle(env.world) > OPEN_ANGLE

    def _lever_grasp(self, env) -> tuple[np.ndarray, np.ndarray]:
        """The grasp pose on the lever bar, from the lever link's true pose."""
        return pose_on_link(env.world, self.door.body, self.door.lever, self.param.lever_grasp_point, GRASP_IN_LEVER)

    def expert(self, env):
        world, door = env.world, self.door
        reach, grasp, press, pull = self.plan().steps
        position, quat = self._lever_grasp(env)
        objects = {"door handle": position}
        yield from grasp_part(position, quat, (reach, grasp), objects)

        lever_angle = world.joint_position(door.body, door.lever)
        yield from arc_keyframes(revolute_axis(world, door.body, door.lever), *self._lever_grasp(env),
                                 lever_angle, PRESS_TO, press, objects, max_step=PRESS_STEP)

        position, quat = self._lever_grasp(env)
        objects = {"door handle": position}
        yield from arc_keyframes(revolute_axis(world, door.body, door.leaf), position, quat,
                                 door.angle(world), PULL_TO, pull, objects)
