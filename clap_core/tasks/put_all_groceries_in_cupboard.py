"""put_all_groceries_in_cupboard: put all seven of GemBench's groceries from the table into the cupboard.

As GemBench's: the crackers box, chocolate and strawberry jello boxes, soup can, spam can, mustard bottle
and sugar box, every one inside the cupboard and the gripper empty at the end. One sub-task per item.

Differs from RLBench: the cupboard has two shelves, the four tall items on the bottom one, the three short
ones on the top one, each item at its own place across; the expert puts the tallest remaining item away
first, so a hand grasping it near its top clears every item still on the table. Seven items fit GemBench's
25 actions only at three keyframes each (grasp, carry in front of the shelf, push in and let go), which
relies on the motion planner backing out of the cupboard and arriving along the fingers (sim/motion.py).
"""

from __future__ import annotations

import numpy as np

from ..sim.assets import load_urdf
from ..sim.assets.groceries import GROCERIES
from ..sim.assets.shelves import GROCERY_SHELVES, ShelfUnit
from ..sim.transforms import quat_from_yaw
from .base import LanguagePlan, Task
from .put_groceries_in_cupboard import grasp_and_shelve, grocery_grasp
from .registry import register
from .scene import sample_positions

SHELVES = ("bottom", "top")
# the order the expert puts the items away (tallest first), with the shelf each goes on
ITEMS = (("sugar box", 0), ("mustard bottle", 0), ("crackers box", 0), ("soup can", 0),
         ("chocolate jello box", 1), ("strawberry jello box", 1), ("spam can", 1))
TABLE_REGION = ((0.0, -0.36), (0.36, 0.36))  # seven items need most of the table in front of the cupboard
HAND_HALF_SPAN = 0.105  # the Panda hand's half width along its fingers
WALL_CLEARANCE = 0.015
# the outermost places across a shelf, from its middle: the hand stays clear of the side walls
PLACES_REACH = GROCERY_SHELVES.inner_width / 2 - HAND_HALF_SPAN - WALL_CLEARANCE
INSERT_DEPTH = 0.10  # m, an item's centre behind the opening when it is let go


def item_steps(item: str, shelf: str) -> tuple[str, str, str]:
    """The step instructions of putting one grocery item away."""
    return (f"grasp the {item}", f"move the {item} in front of the {shelf} shelf of the cupboard",
            f"put the {item} on the {shelf} shelf of the cupboard")


@register
class PutAllGroceriesInCupboard(Task):
    name = "put_all_groceries_in_cupboard"
    variations = {0: ITEMS}
    # three keyframes an item leave no room for a detour: a scene whose expert meets an arm configuration
    # from which a straight push into the shelf is out of reach (about one in twenty) is drawn again
    scenes_checked_by_expert = True

    def instructions(self):
        # GemBench's six (taskvars_instructions_new.json), then one of this project's
        return ["put all of the groceries in the cupboard",
                "pick up all of the groceries and place them in the cupboard", "move the groceries to the shelves",
                "put the groceries on the table into the cupboard", "put away the groceries in the cupboard",
                "put the crackers box, the chocolate jello box, strawberry jello box, soup can, spam can, mustard "
                "bottle and sugar box in the cupboard",
                "clear the groceries off the table into the cupboard"]

    def plan(self):
        return LanguagePlan(tuple(item_steps(item, SHELVES[shelf]) for item, shelf in self.param))

    def build(self, env, rng):
        world = env.world
        # nearer and turned less than the single item's cupboard: the hand must reach its outer places too
        self.cupboard = ShelfUnit(world, GROCERY_SHELVES, (rng.uniform(0.55, 0.59), rng.uniform(-0.05, 0.05)),
                                  rng.uniform(-np.pi / 18, np.pi / 18), "cupboard")
        items = [GROCERIES[name] for name, _ in self.param]
        # keep the table clear in front of the shelves, where the carrying hand passes
        clear = [self.cupboard.approach_disc(0.09, across) for across in np.linspace(-PLACES_REACH, PLACES_REACH, 3)]
        spots = sample_positions(rng, [g.footprint_radius for g in items], region=TABLE_REGION, taken=clear,
                                 margin=0.03)
        for item, spot in zip(items, spots):
            quat = quat_from_yaw(rng.uniform(-np.pi, np.pi))
            body = load_urdf(world, item.urdf(), tuple(spot + [0, 0, item.half_extents[2]]), tuple(quat))
            world.add(item.name, body)

    def places_across(self, env) -> dict[str, float]:
        """Where across its shelf each item goes: offsets from the middle along the cupboard's lateral axis,
        evenly spread as far apart as the hand (wider than any item) leaves room for, in the order the
        shelf's items stand across the table, so that no carry crosses the cupboard and twists the wrist."""
        places = {}
        for shelf in range(len(SHELVES)):
            names = [name for name, s in self.param if s == shelf]
            lateral = np.array([self.cupboard.lateral @ env.world.pose(name)[0] for name in names])
            offsets = np.linspace(-PLACES_REACH, PLACES_REACH, len(names))
            places.update({names[i]: float(offset) for i, offset in zip(np.argsort(lateral), offsets)})
        return places

    def success(self, env):
        return all(any(self.cupboard.contains(shelf, env.world.pose(name)[0]) for shelf in range(len(SHELVES)))
                   and not env.holding(name) for name, _ in self.param)

    def expert(self, env):
        world = env.world
        places = self.places_across(env)
        for index, ((name, shelf), steps) in enumerate(zip(self.param, self.plan().subtasks)):
            item = GROCERIES[name]
            objects = {name: world.pose(name)[0], "cupboard": self.cupboard.compartment_centre(shelf)}
            grasp, closing = grocery_grasp(env, item, self.cupboard)
            yield from grasp_and_shelve(env, name, grasp, closing, item.half_extents, self.cupboard, shelf,
                                        INSERT_DEPTH, steps, objects, places[name], index)
