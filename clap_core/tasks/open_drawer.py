"""open_drawer: grasp the handle of the named drawer of a chest of drawers and pull the drawer open."""

from __future__ import annotations

import numpy as np

from ..sim.assets.cabinet import CHEST_OF_DRAWERS, Cabinet, drawer_names
from ..sim.transforms import gripper_quat
from .base import LanguagePlan, Task
from .registry import register
from .skills import keyframe, wrist_central

OPEN = 0.13  # m out of the carcass: success
PULL = 0.18  # m the expert pulls the handle
PRE_GRASP = 0.08  # m before the handle along the approach
# The hand comes at the handle from above the horizontal: a horizontal approach sits at the Panda's wrist
# limits, and its inverse kinematics often fails.
APPROACH_TILT = np.radians(45)


@register
class OpenDrawer(Task):
    name = "open_drawer"
    variations = {0: "bottom", 1: "middle", 2: "top"}
    cabinet_spec = CHEST_OF_DRAWERS

    def instructions(self):
        d = self.param
        return [f"open the {d} drawer", f"grip the {d} handle and pull the {d} drawer open",
                f"slide the {d} drawer open", f"pull the {d} drawer out", f"open the {d} drawer of the cabinet"]

    def plan(self):
        d = self.param
        return LanguagePlan(((f"move to the handle of the {d} drawer", f"grasp the handle of the {d} drawer",
                              f"pull the {d} drawer open"),))

    @property
    def drawer(self) -> int:
        return drawer_names(self.cabinet_spec.drawers).index(self.param)

    def build(self, env, rng):
        # at the back of the table, facing the robot, turned by up to 20 degrees
        xy = (rng.uniform(0.61, 0.67), rng.uniform(-0.12, 0.12))
        self.cabinet = Cabinet(env.world, self.cabinet_spec, xy, rng.uniform(-np.pi / 9, np.pi / 9))

    def success(self, env):
        return self.cabinet.opening(self.drawer) > OPEN

    def expert(self, env):
        grip, pull, closing = self.cabinet.handle(self.drawer)
        objects = {f"{self.param} drawer handle": grip}
        approach = -np.cos(APPROACH_TILT) * pull - np.sin(APPROACH_TILT) * np.array([0.0, 0.0, 1.0])
        quat = gripper_quat(approach, wrist_central(closing))
        reach, grasp, pull_open = self.plan().steps
        yield keyframe(grip - PRE_GRASP * approach, quat, True, reach, objects)
        yield keyframe(grip, quat, False, grasp, objects, ignore_collisions=True)
        yield keyframe(grip + PULL * pull, quat, False, pull_open, objects, ignore_collisions=True)
