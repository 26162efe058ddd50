"""open_drawer: grasp the handle of the named drawer of a chest of drawers and pull the drawer open.

Also home of the drawer skills the other drawer tasks share: how the hand meets a handle, and the
reach-grasp-pull of a drawer.
"""

from __future__ import annotations

import numpy as np

from ..sim.assets.cabinet import CHEST_OF_DRAWERS, Cabinet, CabinetSpec, drawer_names
from ..sim.transforms import gripper_quat
from .base import Keyframe, LanguagePlan, Task
from .registry import register
from .skills import keyframe, wrist_central

OPEN = 0.15  # m out of the carcass: success, as RLBench's
PULL = 0.18  # m the expert pulls the handle
PRE_GRASP = 0.08  # m before the handle along the approach
# How far the hand's approach points below the horizontal, per handle kind. The pull towards the robot bends
# the wrist up, towards its joint limit, the more the flatter the hand comes (at 45 degrees some pulls of the
# middle drawer ran into it, at 55 some long ones): a handle the fingers close on sideways is met steeply.
# Across a level bar the fingers close up and down, and at a steep approach the upper open finger and the top
# of the hand (21 cm along the closing axis) reach into the drawer front and the handle above: a level bar is
# met nearly level.
APPROACH_TILT = {"vertical_bar": np.radians(65), "knob": np.radians(65), "horizontal_bar": np.radians(30)}


def handle_approach(cabinet: Cabinet, drawer: int) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Where the hand takes the drawer's handle: the grip point, the pulling direction, the approach
    direction (into the drawer front, tilted down) and the hand's orientation."""
    grip, pull, closing = cabinet.handle(drawer)
    tilt = APPROACH_TILT[cabinet.spec.handle.kind]
    approach = -np.cos(tilt) * pull - np.sin(tilt) * np.array([0.0, 0.0, 1.0])
    return grip, pull, approach, gripper_quat(approach, wrist_central(closing))


def pull_open(cabinet: Cabinet, drawer: int, steps: tuple[str, str, str], objects, pull_length: float = PULL,
              subtask: int = 0) -> list[Keyframe]:
    """Reach before the handle (collision-checked), move onto it and close, pull `pull_length` straight out."""
    grip, pull, approach, quat = handle_approach(cabinet, drawer)
    reach, grasp, pull_out = steps
    return [
        keyframe(grip - PRE_GRASP * approach, quat, True, reach, objects, subtask=subtask),
        keyframe(grip, quat, False, grasp, objects, ignore_collisions=True, subtask=subtask),
        keyframe(grip + pull_length * pull, quat, False, pull_out, objects, ignore_collisions=True, subtask=subtask),
    ]


def pull_open_steps(drawer: str) -> tuple[str, str, str]:
    return (f"move to the handle of the {drawer} drawer", f"grasp the handle of the {drawer} drawer",
            f"pull the {drawer} drawer open")


@register
class OpenDrawer(Task):
    name = "open_drawer"
    variations = {0: "bottom", 1: "middle", 2: "top"}
    cabinet_spec: CabinetSpec = CHEST_OF_DRAWERS
    # where the cabinet's footprint centre stands: at the back of the table, facing the robot, turned by up
    # to 22.5 degrees (RLBench's range)
    cabinet_x = (0.61, 0.67)
    cabinet_y = (-0.12, 0.12)
    cabinet_yaw = (-np.pi / 8, np.pi / 8)

    def instructions(self):
        d = self.param
        return [f"open the {d} drawer", f"grip the {d} handle and pull the {d} drawer open",
                f"slide the {d} drawer open", f"pull the {d} drawer out", f"open the {d} drawer of the cabinet"]

    def plan(self):
        return LanguagePlan((pull_open_steps(self.param),))

    @property
    def drawer_name(self) -> str:
        return self.param

    @property
    def drawer(self) -> int:
        return drawer_names(self.cabinet_spec.drawers).index(self.drawer_name)

    def build(self, env, rng):
        xy = (rng.uniform(*self.cabinet_x), rng.uniform(*self.cabinet_y))
        self.cabinet = Cabinet(env.world, self.cabinet_spec, xy, rng.uniform(*self.cabinet_yaw))

    def success(self, env):
        return self.cabinet.opening(self.drawer) > OPEN

    def expert(self, env):
        objects = {f"{self.drawer_name} drawer handle": self.cabinet.handle(self.drawer)[0]}
        yield from pull_open(self.cabinet, self.drawer, self.plan().steps, objects)
