"""slide_block_to_color_target: push the block, without grasping it, onto the target of the named colour.

Four flat targets stand on a ring around the block, one in each quarter, so that the straight push to
any of them crosses no other target. The expert pushes with the closed fingers side by side (a 3.6 cm
flat face) in straight moves, and after each move re-measures the block and corrects the direction.
"""

from __future__ import annotations

import numpy as np
import pybullet as pb

from ..sim.assets import load_urdf
from ..sim.assets.objects import block_urdf, flat_target_urdf
from ..sim.transforms import matrix_from_quat, quat_from_yaw, top_down_quat, yaw_of
from ..sim.world import TABLE_HEIGHT
from .base import LanguagePlan, Task
from .colors import rgba
from .registry import register
from .skills import keyframe, up

BLOCK = 0.045
BLOCK_COLOUR = "gray"
TARGET = 0.08  # side of a target square
SLIDE_AFTER_PUSH = 0.007  # how far the block glides on once the pusher stops (measured at 0.3 m/s)
RING = (0.12, 0.15)  # distance range from the block to each target's centre
BLOCK_REGION = ((0.22, -0.10), (0.32, 0.10))  # keeps every target reachable at table height
TRAINED_TARGETS = ("green", "blue")  # in every scene
# Colours of the remaining targets, unless the variation names an L2 one: never pink or yellow, the L2 targets.
OTHER_TARGETS = ("red", "orange", "white", "purple")
PUSHER_HALF_DEPTH = 0.011  # closed fingertips, from the grasp link to their face along the push
PUSH_HEIGHT = 0.018  # grasp link above the table: fingertips about 1 cm up, below the block's middle
BEHIND = 0.02  # gap between the fingertips and the block before a push
ON_TARGET = TARGET / 4  # the expert stops once the block's centre is this close to the target's
MAX_PUSHES = 4
LIFT = 0.08  # clearance above the block when moving behind it


def _support(block_yaw: float, direction: np.ndarray) -> float:
    """How far the square block extends from its centre along a horizontal direction."""
    angle = np.arctan2(direction[1], direction[0]) - block_yaw
    return BLOCK / 2 * (abs(np.cos(angle)) + abs(np.sin(angle)))


@register
class SlideBlockToColorTarget(Task):
    name = "slide_block_to_color_target"
    variations = {0: "green", 1: "blue", 2: "pink", 3: "yellow"}

    def instructions(self):
        c = self.param
        return [f"slide the block to the {c} target", f"push the block onto the {c} square",
                f"slide the block until it sits on the {c} target", f"shove the block over to the {c} target"]

    def plan(self):
        return LanguagePlan((("move the closed gripper behind the block",
                              f"slide the block to the {self.param} target"),))

    def build(self, env, rng):
        world = env.world
        (x0, y0), (x1, y1) = BLOCK_REGION
        block = np.array([rng.uniform(x0, x1), rng.uniform(y0, y1)])
        block_quat = quat_from_yaw(rng.uniform(-np.pi, np.pi))
        body = world.add("block", load_urdf(world, block_urdf((BLOCK,) * 3, rgba(BLOCK_COLOUR)),
                                            (*block, TABLE_HEIGHT + BLOCK / 2), tuple(block_quat)))
        named = () if self.param in TRAINED_TARGETS else (self.param,)
        others = rng.choice(OTHER_TARGETS, size=4 - len(TRAINED_TARGETS) - len(named), replace=False)
        colours = rng.permutation([*TRAINED_TARGETS, *named, *others])
        angles = rng.uniform(-np.pi, np.pi) + np.arange(4) * np.pi / 2
        distances = rng.uniform(*RING, size=4)
        for colour, angle, distance in zip(colours, angles, distances):
            centre = block + distance * np.array([np.cos(angle), np.sin(angle)])
            target = load_urdf(world, flat_target_urdf((TARGET, TARGET), rgba(colour)), (*centre, TABLE_HEIGHT + 0.001),
                               tuple(quat_from_yaw(angle)), fixed=True)
            world.add(f"{colour}_target", target)
            # targets are painted on the table: the block slides over them instead of catching on their edge
            pb.setCollisionFilterPair(body, target, -1, -1, 0, physicsClientId=world.client)

    def success(self, env):
        centre, quat = env.world.pose(f"{self.param}_target")
        local = (env.world.pose("block")[0] - centre) @ matrix_from_quat(quat)
        return bool(np.all(np.abs(local[:2]) < TARGET / 2))

    def expert(self, env):
        world = env.world
        target = world.pose(f"{self.param}_target")[0]
        behind, slide = self.plan().steps
        for push in range(MAX_PUSHES):
            block, block_quat = world.pose("block")
            offset = target[:2] - block[:2]
            if np.linalg.norm(offset) < ON_TARGET:
                return
            direction = offset / np.linalg.norm(offset)
            reach = _support(yaw_of(block_quat), -direction) + PUSHER_HALF_DEPTH
            start = np.array([*(block[:2] - direction * (reach + BEHIND)), TABLE_HEIGHT + PUSH_HEIGHT])
            # the pusher stops short so that the block, its near face BLOCK/2 behind its centre, glides on
            # onto the target's centre
            end_gap = BLOCK / 2 + PUSHER_HALF_DEPTH + SLIDE_AFTER_PUSH
            end = np.array([*(target[:2] - direction * end_gap), start[2]])
            # fingers side by side across the push: their widest face meets the block
            quat = top_down_quat(np.arctan2(direction[1], direction[0]) + np.pi / 2)
            objects = {"block": block, f"{self.param} target": target}
            step = behind if push == 0 else slide  # a correction is part of the sliding
            if push > 0:  # straight up first: a planned path could sweep the low fingers through the block
                gripper, gripper_quat = env.robot.grasp_pose()
                yield keyframe(up(gripper, LIFT), gripper_quat, False, step, objects, ignore_collisions=True)
            yield keyframe(up(start, LIFT), quat, False, step, objects)
            yield keyframe(start, quat, False, step, objects, ignore_collisions=True)
            yield keyframe(end, quat, False, slide, objects, ignore_collisions=True)
