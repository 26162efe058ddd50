"""open_box: take the tab on the front edge of the box's lid and swing the lid up around its back hinge."""

from __future__ import annotations

import numpy as np

from ..sim.assets.box_lid import BoxParams, load_lidded_box
from ..sim.transforms import gripper_quat, matrix_from_quat
from ..sim.world import TABLE_HEIGHT
from .base import LanguagePlan, Task
from .hinge_motion import arc_keyframes, grasp_part, pose_on_link, revolute_axis
from .registry import register

OPEN_ANGLE = np.radians(60.0)  # success: the lid turned at least this far
LIFT_TO = np.radians(80.0)
TAB_GRIP_DEPTH = 0.015  # grasp point in from the tab's outer end: the hand stays clear of the lid's edge
PLACEMENT = ((0.18, -0.20), (0.34, 0.20))  # box bottom centre
MAX_YAW = np.radians(20.0)


@register
class OpenBox(Task):
    name = "open_box"
    variations = {0: BoxParams()}

    def instructions(self):
        return ["open the box", "lift the lid of the box open", "open the box's lid",
                "grasp the lid of the box and swing it open"]

    def plan(self):
        return LanguagePlan((("move in front of the box lid", "grasp the edge of the lid", "lift the lid open"),))

    def build(self, env, rng):
        (x0, y0), (x1, y1) = PLACEMENT
        position = (rng.uniform(x0, x1), rng.uniform(y0, y1), TABLE_HEIGHT)
        self.box = load_lidded_box(env.world, self.param, position, rng.uniform(-MAX_YAW, MAX_YAW))
        env.world.add("box", self.box.body)

    def success(self, env):
        return self.box.angle(env.world) > OPEN_ANGLE

    def _tab_grasp(self, env, side: float) -> tuple[np.ndarray, np.ndarray]:
        """The grasp on the tab from the lid's `side` (+1: from +y in the lid's frame), level, the fingers
        pinching the tab from above and below. Turning the lid then only rolls the hand about its approach
        axis (the Panda's last joint); a grasp from the front would pitch the wrist by the lid's angle, out
        of the Panda's reach this low."""
        grasp_in_lid = gripper_quat((0.0, -side, 0.0), (0.0, 0.0, side))
        return pose_on_link(env.world, self.box.body, self.box.lid, self.param.tab_point(TAB_GRIP_DEPTH), grasp_in_lid)

    def expert(self, env):
        world, box = env.world, self.box
        reach, grasp, lift = self.plan().steps
        lid_origin, lid_quat = world.pose(box.body, box.lid)
        # come from the side that faces the robot's centre line, so that the arm does not reach across
        side = -1.0 if (lid_origin + matrix_from_quat(lid_quat) @ self.param.tab_point(0.0))[1] >= 0 else 1.0
        position, quat = self._tab_grasp(env, side)
        objects = {"box lid": position}
        yield from grasp_part(position, quat, (reach, grasp), objects)
        yield from arc_keyframes(revolute_axis(world, box.body, box.lid), *self._tab_grasp(env, side),
                                 box.angle(world), LIFT_TO, lift, objects)
