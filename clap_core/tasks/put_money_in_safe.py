"""put_money_in_safe: pick up the stack of money from the table and put it on the named shelf of the safe.

Also home of `PutInSafe`, the scene, success check and expert every task that puts one object from the table
on a shelf of the safe shares (put_cube_in_safe puts a cube there).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import ClassVar

import numpy as np

from ..sim.assets import load_urdf
from ..sim.assets.groceries import MONEY_SIZE, money_urdf
from ..sim.assets.shelves import SAFE, SAFE_SHELVES, ShelfUnit
from ..sim.transforms import matrix_from_quat, quat_from_yaw
from .base import LanguagePlan, Task
from .put_groceries_in_cupboard import pick_and_shelve
from .registry import register
from .scene import sample_positions

ITEM_REGION = ((0.05, -0.30), (0.35, 0.30))  # in front of the safe


@dataclass(frozen=True)
class SafeItem:
    """An object to put in the safe, a box of full extents `size` lying on the table. The fingers close along
    one of its `grasp_axes` (local axes narrower than the open fingers), `grasp_height` above its centre;
    it is let go `release_depth` behind the shelf's opening."""

    name: str
    size: tuple[float, float, float]
    urdf: str
    grasp_axes: tuple[int, ...]
    grasp_height: float
    release_depth: float

    @property
    def half_extents(self) -> np.ndarray:
        return np.asarray(self.size) / 2


class PutInSafe(Task):
    """One object from the table onto the shelf of the safe that the variation names."""

    item: ClassVar[SafeItem]

    def plan(self):
        s, it = self.param, self.item.name
        return LanguagePlan(((f"move above the {it}", f"grasp the {it}", f"lift the {it}",
                              f"move the {it} in front of the {s} shelf of the safe",
                              f"put the {it} on the {s} shelf of the safe", "move the gripper back out of the safe"),))

    @property
    def shelf(self) -> int:
        return SAFE_SHELVES.index(self.param)

    def build(self, env, rng):
        world = env.world
        self.safe = ShelfUnit(world, SAFE, (rng.uniform(0.58, 0.64), rng.uniform(-0.1, 0.1)),
                              rng.uniform(-np.pi / 9, np.pi / 9), "safe")
        (spot,) = sample_positions(rng, [float(np.hypot(*self.item.size[:2])) / 2], region=ITEM_REGION)
        quat = quat_from_yaw(rng.uniform(-np.pi, np.pi))
        body = load_urdf(world, self.item.urdf, tuple(spot + [0, 0, self.item.size[2] / 2]), tuple(quat))
        world.add(self.item.name, body)

    def success(self, env):
        """On the shelf and let go, as RLBench's."""
        return self.safe.contains(self.shelf, env.world.pose(self.item.name)[0]) and not env.holding(self.item.name)

    def expert(self, env):
        item = self.item
        pos, quat = env.world.pose(item.name)
        # of the graspable axes, the one nearest the direction across the safe: the wrist then turns least
        axes = matrix_from_quat(quat)[:, list(item.grasp_axes)]
        closing = axes[:, np.argmax(np.abs(self.safe.lateral @ axes))]
        grasp = pos + [0.0, 0.0, item.grasp_height]
        objects = {item.name: pos, f"{self.param} shelf of the safe": self.safe.compartment_centre(self.shelf)}
        yield from pick_and_shelve(env, item.name, grasp, closing, item.half_extents, self.safe, self.shelf,
                                   item.release_depth, self.plan().steps, objects)


# Grasped across its narrow side with the fingertips just above the table, and let go standing on edge and
# leaning in, not far behind the opening: it then falls flat inwards.
MONEY = SafeItem("money", MONEY_SIZE, money_urdf(), grasp_axes=(1,), grasp_height=0.004, release_depth=0.06)


@register
class PutMoneyInSafe(PutInSafe):
    name = "put_money_in_safe"
    variations = {0: "bottom", 1: "middle", 2: "top"}
    item = MONEY

    def instructions(self):
        s = self.param
        return [f"put the money away in the safe on the {s} shelf", f"leave the money on the {s} shelf of the safe",
                f"place the stack of money on the {s} shelf of the safe",
                f"stash the money on the {s} shelf of the safe",
                f"pick up the money and put it in the safe on the {s} shelf"]
