"""put_money_in_safe: pick up the stack of money from the table and put it on the named shelf of the safe."""

from __future__ import annotations

import numpy as np

from ..sim.assets import load_urdf
from ..sim.assets.groceries import MONEY_SIZE, money_urdf
from ..sim.assets.shelves import SAFE, SAFE_SHELVES, ShelfUnit
from ..sim.transforms import matrix_from_quat, quat_from_yaw
from .base import LanguagePlan, Task
from .put_groceries_in_cupboard import pick_and_shelve
from .registry import register
from .scene import sample_positions

MONEY_REGION = ((0.05, -0.30), (0.35, 0.30))  # in front of the safe
# How far behind the opening the money is let go, standing on edge and leaning in: it then falls flat inwards.
RELEASE_DEPTH = 0.06


@register
class PutMoneyInSafe(Task):
    name = "put_money_in_safe"
    variations = {0: "bottom", 1: "middle"}

    def instructions(self):
        s = self.param
        return [f"put the money away in the safe on the {s} shelf", f"leave the money on the {s} shelf of the safe",
                f"place the stack of money on the {s} shelf of the safe",
                f"stash the money on the {s} shelf of the safe",
                f"pick up the money and put it in the safe on the {s} shelf"]

    def plan(self):
        s = self.param
        return LanguagePlan((("move above the money", "grasp the money", "lift the money",
                              f"move the money in front of the {s} shelf of the safe",
                              f"put the money on the {s} shelf of the safe", "move the gripper back out of the safe"),))

    @property
    def shelf(self) -> int:
        return SAFE_SHELVES.index(self.param)

    def build(self, env, rng):
        world = env.world
        self.safe = ShelfUnit(world, SAFE, (rng.uniform(0.58, 0.64), rng.uniform(-0.1, 0.1)),
                              rng.uniform(-np.pi / 9, np.pi / 9), "safe")
        (spot,) = sample_positions(rng, [float(np.hypot(*MONEY_SIZE[:2])) / 2], region=MONEY_REGION)
        quat = quat_from_yaw(rng.uniform(-np.pi, np.pi))
        world.add("money", load_urdf(world, money_urdf(), tuple(spot + [0, 0, MONEY_SIZE[2] / 2]), tuple(quat)))

    def success(self, env):
        return self.safe.contains(self.shelf, env.world.pose("money")[0])

    def expert(self, env):
        pos, quat = env.world.pose("money")
        grasp = pos + [0.0, 0.0, 0.004]  # fingertips just above the table
        objects = {"money": pos, f"{self.param} shelf of the safe": self.safe.compartment_centre(self.shelf)}
        yield from pick_and_shelve(env, "money", grasp, matrix_from_quat(quat)[:, 1], np.asarray(MONEY_SIZE) / 2,
                                   self.safe, self.shelf, RELEASE_DEPTH, self.plan().steps, objects)
