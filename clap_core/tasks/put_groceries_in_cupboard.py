"""put_groceries_in_cupboard: pick the named grocery item from the table and put it into the cupboard.

As GemBench's: all nine groceries stand on the table in every scene, training included, so that the L2 items
(mustard bottle, sugar box) are seen in training as distractors and the L2 novelty is which one is asked for.
Success as RLBench's: the item inside the cupboard and let go.

Also home of the expert skills of every task that puts an object into a shelf unit: `pick_and_shelve` (six
keyframes) and `grasp_and_shelve` (three, for put_all_groceries_in_cupboard's seven items in 25 actions).
"""

from __future__ import annotations

from typing import Iterator

import numpy as np
import pybullet as pb

from ..sim.assets import load_urdf
from ..sim.assets.groceries import GROCERIES, Grocery
from ..sim.assets.shelves import CUPBOARD, ShelfUnit, box_corners
from ..sim.transforms import gripper_quat, matrix_from_quat, quat_from_yaw
from .base import Keyframe, LanguagePlan, Task
from .registry import register
from .scene import sample_positions
from .skills import keyframe, pick, wrist_central

# nine items need most of the table in front of the cupboard: near the robot's base and far to the sides
ALL_ITEMS_REGION = ((-0.02, -0.38), (0.37, 0.38))
# The hand carries an object into a compartment pointing down by this much: a horizontal hand sits at the
# Panda's wrist limits, and a tilted one leans a tall object's top inwards, so that it falls inside.
INSERT_TILT = np.radians(45)


def insertion_quat(unit: ShelfUnit) -> np.ndarray:
    """The hand's orientation for carrying an object into a compartment of `unit`: pointing INSERT_TILT
    down into it, the fingers closing across its opening in the sense that keeps the wrist mid-range."""
    approach = np.cos(INSERT_TILT) * unit.inward - np.sin(INSERT_TILT) * np.array([0.0, 0.0, 1.0])
    return gripper_quat(approach, wrist_central(unit.lateral))


def top_down_grasp_quat(unit: ShelfUnit, grasp_closing) -> np.ndarray:
    """A top-down grasp with the fingers closing along `grasp_closing` (horizontal), in the sense nearer
    the closing used to insert into `unit`: the wrist then rolls a quarter turn at most on the way."""
    closing = wrist_central(unit.lateral)
    grasp_closing = np.asarray(grasp_closing) * (1.0 if np.dot(grasp_closing, closing) >= 0 else -1.0)
    return gripper_quat((0.0, 0.0, -1.0), grasp_closing)


def held_insertion(env, body: str, half_extents, unit: ShelfUnit, quat, compartment: int, depth: float,
                   across: float) -> tuple[np.ndarray, np.ndarray]:
    """`unit.insertion` for the object the hand holds now, its corners relative to the grasp link read
    from the simulator, at the orientation `quat` the hand will carry it in."""
    hand_pos, hand_quat = env.robot.grasp_pose()
    rel_pos, rel_quat = pb.multiplyTransforms(*pb.invertTransform(hand_pos, hand_quat), *env.world.pose(body))
    corners = box_corners(half_extents, rel_pos, rel_quat)
    return unit.insertion(compartment, corners @ matrix_from_quat(quat).T, depth, across)


def pick_and_shelve(env, body: str, grasp_position, grasp_closing, half_extents, unit: ShelfUnit, compartment: int,
                    depth: float, steps: tuple[str, ...], objects, across: float = 0.0,
                    subtask: int = 0) -> Iterator[Keyframe]:
    """Six keyframes: reach above the object, grasp it from above with the fingers closing along
    `grasp_closing` (horizontal), lift it; then turn the hand to point into the compartment in front of its
    opening (collision-checked), carry the object straight in until its centre is `depth` behind the opening
    and `across` from its middle, release it, and back straight out."""
    reach, grasp, lift, carry, put, withdraw = steps
    quat = insertion_quat(unit)
    yield from pick(grasp_position, top_down_grasp_quat(unit, grasp_closing), (reach, grasp, lift), objects,
                    subtask=subtask)
    outside, inside = held_insertion(env, body, half_extents, unit, quat, compartment, depth, across)
    yield keyframe(outside, quat, False, carry, objects, subtask=subtask)
    yield keyframe(inside, quat, True, put, objects, ignore_collisions=True, subtask=subtask)
    yield keyframe(outside, quat, True, withdraw, objects, ignore_collisions=True, subtask=subtask)


def grasp_and_shelve(env, body: str, grasp_position, grasp_closing, half_extents, unit: ShelfUnit,
                     compartment: int, depth: float, steps: tuple[str, str, str], objects, across: float = 0.0,
                     subtask: int = 0) -> Iterator[Keyframe]:
    """`pick_and_shelve` in three keyframes, for tasks that shelve many objects within the protocol's 25
    actions: a planned move straight to the grasp, closing (the motion planner arrives along the fingers
    beside an object), a planned carry in front of the opening (the planner lifts a held object straight
    up first), and the straight push in with the release. No withdraw: the next planned move backs the
    open hand out of the compartment before it plans."""
    grasp, carry, put = steps
    quat = insertion_quat(unit)
    yield keyframe(grasp_position, top_down_grasp_quat(unit, grasp_closing), False, grasp, objects, subtask=subtask)
    outside, inside = held_insertion(env, body, half_extents, unit, quat, compartment, depth, across)
    yield keyframe(outside, quat, False, carry, objects, subtask=subtask)
    yield keyframe(inside, quat, True, put, objects, ignore_collisions=True, subtask=subtask)


def grocery_grasp(env, item: Grocery, cupboard: ShelfUnit) -> tuple[np.ndarray, np.ndarray]:
    """Where and across what to grasp a grocery item standing on the table: near its top, a box across its
    thin side, a round item across the cupboard (the hand then only pitches to turn)."""
    pos, quat = env.world.pose(item.name)
    closing = matrix_from_quat(quat)[:, 0] if item.kind == "box" else cupboard.lateral
    top = pos[2] + item.half_extents[2]
    return np.array([pos[0], pos[1], top - min(0.025, item.half_extents[2])]), closing


def shelve_grocery(env, item: Grocery, cupboard: ShelfUnit, steps: tuple[str, ...], objects) -> Iterator[Keyframe]:
    """`pick_and_shelve` for a grocery item standing on the table (`grocery_grasp`), let go midway in."""
    grasp, closing = grocery_grasp(env, item, cupboard)
    yield from pick_and_shelve(env, item.name, grasp, closing, item.half_extents, cupboard, 0,
                               cupboard.spec.inner_depth / 2, steps, objects)


def grocery_steps(item: str) -> tuple[str, ...]:
    """The step instructions of putting one grocery item into the cupboard."""
    return (f"move above the {item}", f"grasp the {item}", f"lift the {item}",
            f"move the {item} in front of the cupboard", f"put the {item} into the cupboard",
            "move the gripper back out of the cupboard")


@register
class PutGroceriesInCupboard(Task):
    name = "put_groceries_in_cupboard"
    variations = {0: "crackers box", 3: "soup can", 7: "mustard bottle", 8: "sugar box"}

    def instructions(self):
        g = self.param
        # GemBench's four, then a paraphrase of this project's
        return [f"put the {g} in the cupboard", f"pick up the {g} and place it in the cupboard",
                f"move the {g} to the bottom shelf", f"put away the {g} in the cupboard",
                f"grasp the {g} and put it inside the cupboard"]

    def plan(self):
        return LanguagePlan((grocery_steps(self.param),))

    def build(self, env, rng):
        world = env.world
        self.cupboard = ShelfUnit(world, CUPBOARD, (rng.uniform(0.58, 0.64), rng.uniform(-0.1, 0.1)),
                                  rng.uniform(-np.pi / 9, np.pi / 9), "cupboard")
        # the largest first: they find room while the table is still empty
        items = sorted(GROCERIES.values(), key=lambda g: -g.footprint_radius)
        spots = sample_positions(rng, [g.footprint_radius for g in items], region=ALL_ITEMS_REGION, margin=0.015,
                                 taken=[self.cupboard.approach_disc(0.12)])
        for item, spot in zip(items, spots):
            quat = quat_from_yaw(rng.uniform(-np.pi, np.pi))
            body = load_urdf(world, item.urdf(), tuple(spot + [0, 0, item.half_extents[2]]), tuple(quat))
            world.add(item.name, body)

    def success(self, env):
        return self.cupboard.contains(0, env.world.pose(self.param)[0]) and not env.holding(self.param)

    def expert(self, env):
        objects = {self.param: env.world.pose(self.param)[0], "cupboard": self.cupboard.compartment_centre(0)}
        yield from shelve_grocery(env, GROCERIES[self.param], self.cupboard, self.plan().steps, objects)
