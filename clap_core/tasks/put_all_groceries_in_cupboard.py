"""put_all_groceries_in_cupboard: put every grocery item on the table into the cupboard.

Long-horizon: one sub-task per item, each the pick-and-shelve of put_groceries_in_cupboard, into its own
place across a cupboard wide enough for them all. Success needs every item inside and let go (the gripper
empty at the end), as GemBench's.

Differs from GemBench: four of GemBench's seven groceries. The expert's six keyframes per item make 42 for
seven, beyond the protocol's 25 actions, and the three-keyframe forms tried (issue 8) failed: RRT-Connect
finds no way out of the compartment to the next item, and a collision-checked carry into it collides there.
"""

from __future__ import annotations

import numpy as np

from ..sim.assets import load_urdf
from ..sim.assets.groceries import GROCERIES
from ..sim.assets.shelves import LARGE_CUPBOARD, ShelfUnit
from ..sim.transforms import quat_from_yaw
from .base import LanguagePlan, Task
from .put_groceries_in_cupboard import ITEM_REGION, grocery_steps, shelve_grocery
from .registry import register
from .scene import sample_positions

HAND_HALF_SPAN = 0.105  # the Panda hand's half width along its fingers
WALL_CLEARANCE = 0.015
# the outermost places across the cupboard, from its middle: the hand stays clear of the side walls
PLACES_REACH = LARGE_CUPBOARD.inner_width / 2 - HAND_HALF_SPAN - WALL_CLEARANCE


@register
class PutAllGroceriesInCupboard(Task):
    name = "put_all_groceries_in_cupboard"
    # training items only (never an L2 one), in the order the expert puts them away
    variations = {0: ("crackers box", "soup can", "spam can", "chocolate jello box")}

    def instructions(self):
        return ["put all of the groceries in the cupboard", "put away every grocery item in the cupboard",
                "move all the groceries from the table into the cupboard",
                "pick up each grocery item and place it inside the cupboard",
                "clear the groceries off the table into the cupboard"]

    def plan(self):
        return LanguagePlan(tuple(grocery_steps(item) for item in self.param))

    def build(self, env, rng):
        world = env.world
        # nearer and turned less than the single item's cupboard: the hand must reach its outer places too
        self.cupboard = ShelfUnit(world, LARGE_CUPBOARD, (rng.uniform(0.55, 0.59), rng.uniform(-0.05, 0.05)),
                                  rng.uniform(-np.pi / 18, np.pi / 18), "cupboard")
        items = [GROCERIES[g] for g in self.param]
        # keep the table clear in front of every place the items go to, where the carrying hand passes
        clear = [self.cupboard.approach_disc(0.09, across) for across in np.linspace(-PLACES_REACH, PLACES_REACH, 3)]
        spots = sample_positions(rng, [g.footprint_radius for g in items], region=ITEM_REGION, taken=clear)
        for item, spot in zip(items, spots):
            quat = quat_from_yaw(rng.uniform(-np.pi, np.pi))
            body = load_urdf(world, item.urdf(), tuple(spot + [0, 0, item.half_extents[2]]), tuple(quat))
            world.add(item.name, body)

    def places_across(self, env) -> dict[str, float]:
        """Where across the cupboard each item goes: offsets from its middle along its lateral axis, evenly
        spread as far apart as the hand (wider than any item) leaves room for, in the order the items stand
        across the table, so that no carry crosses the cupboard and twists the wrist."""
        lateral = np.array([self.cupboard.lateral @ env.world.pose(g)[0] for g in self.param])
        places = np.linspace(-PLACES_REACH, PLACES_REACH, len(self.param))
        return {self.param[i]: float(p) for i, p in zip(np.argsort(lateral), places)}

    def success(self, env):
        return all(self.cupboard.contains(0, env.world.pose(g)[0]) and not env.holding(g) for g in self.param)

    def expert(self, env):
        world = env.world
        places = self.places_across(env)
        for index, name in enumerate(self.param):
            objects = {name: world.pose(name)[0], "cupboard": self.cupboard.compartment_centre(0)}
            yield from shelve_grocery(env, GROCERIES[name], self.cupboard, grocery_steps(name), objects, places[name],
                                      subtask=index)
