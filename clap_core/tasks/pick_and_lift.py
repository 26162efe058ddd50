"""pick_and_lift: grasp the block of the named colour and lift it to the target sphere.

Success as RLBench's: the object grasped and inside the target region (a sphere of TARGET_TOLERANCE around the
target), so that an object pushed or thrown there does not count."""

from __future__ import annotations

import numpy as np

from ..sim.assets import load_urdf
from ..sim.assets.objects import block_urdf, marker_urdf
from ..sim.transforms import quat_from_yaw, top_down_quat, yaw_of
from ..sim.world import TABLE_HEIGHT
from .base import LanguagePlan, Task
from .colors import palette, rgba
from .registry import register
from .scene import sample_positions
from .skills import keyframe, pick

BLOCK = 0.045
UNSEEN = ("teal", "violet", "black")  # L2 colours of this task: never distractors
TARGET_TOLERANCE = 0.04  # m from the target sphere's centre to the object's


def lifted_to(env, name: str, target) -> bool:
    """The named object is held by the gripper, its centre within TARGET_TOLERANCE of `target`."""
    pos, _ = env.world.pose(name)
    return env.holding(name) and float(np.linalg.norm(pos - target)) < TARGET_TOLERANCE


@register
class PickAndLift(Task):
    name = "pick_and_lift"
    variations = {0: "red", 2: "lime", 7: "cyan", 14: "teal", 16: "violet", 18: "black"}

    def instructions(self):
        c = self.param
        return [f"pick up the {c} block and lift it up to the target",
                f"grasp the {c} block to the target", f"lift the {c} block up to the target",
                f"pick up the {c} cube and raise it to the sphere"]

    def plan(self):
        c = self.param
        return LanguagePlan(((f"move above the {c} block", f"grasp the {c} block", f"lift the {c} block",
                              f"move the {c} block to the target"),))

    def build(self, env, rng):
        world = env.world
        exclude = {self.param, *UNSEEN}
        distractors = rng.choice(palette(exclude), size=2, replace=False)
        spots = sample_positions(rng, [0.045] * 3)
        self.blocks = {}
        for name, colour, pos in zip(("block", "distractor0", "distractor1"), (self.param, *distractors), spots):
            quat = quat_from_yaw(rng.uniform(-np.pi, np.pi))
            body = load_urdf(world, block_urdf((BLOCK,) * 3, rgba(colour)), tuple(pos + [0, 0, BLOCK / 2]), tuple(quat))
            world.add(name, body, f"{colour} block")
        xy = sample_positions(rng, [0.05])[0][:2]
        self.target = np.array([*xy, TABLE_HEIGHT + rng.uniform(0.20, 0.30)])
        world.add("target", load_urdf(world, marker_urdf(0.03, (0.9, 0.9, 0.9, 0.5)), tuple(self.target), fixed=True),
                  "target sphere")

    def success(self, env):
        return lifted_to(env, "block", self.target)

    def expert(self, env):
        pos, quat = env.world.pose("block")
        c = self.param
        objects = {f"{c} block": pos, "target": self.target}
        grip = top_down_quat(yaw_of(quat))
        reach, grasp, lift, move = self.plan().steps
        yield from pick(pos, grip, (reach, grasp, lift), objects)
        yield keyframe(self.target, grip, False, move, objects, ignore_collisions=False)

