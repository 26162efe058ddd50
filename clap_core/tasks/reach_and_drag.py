"""reach_and_drag: grasp a stick by one end, put its other end behind the cube and drag the cube onto
the target of the named colour.

The stick is held horizontally, across the drag direction, so its far end sweeps the cube ahead of it
like a rake; the hand stays beside the cube, on whichever side keeps it within the arm's reach."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pybullet as pb

from ..errors import SceneError
from ..sim.assets import load_urdf
from ..sim.assets.objects import block_urdf, flat_target_urdf
from ..sim.robot import BASE_POSITION
from ..sim.transforms import matrix_from_quat, quat_from_yaw, top_down_quat, yaw_of
from ..sim.world import TABLE_HEIGHT
from .base import LanguagePlan, Task
from .colors import palette, rgba
from .registry import register
from .scene import WORKSPACE, sample_positions
from .skills import keyframe, pick, up

UNSEEN = ("navy", "cyan")  # L2 colours of this task: never distractors
DISTRACTORS = 3
CUBE = 0.04
CUBE_RGBA = (0.8, 0.8, 0.78, 1.0)
TARGET = 0.08  # side of the target squares
# The targets are paint on the table: sunk into it but for half a millimetre and without collision
# shapes in effect, so that the cube slides across them rather than catching on their edges.
TARGET_Z = TABLE_HEIGHT + 0.0005 - 0.002 / 2  # centre of flat_target_urdf's 2 mm thick square
STICK = np.array([0.28, 0.022, 0.025])  # length, width, height
STICK_RGBA = (0.55, 0.35, 0.2, 1.0)
GRIP_INSET = 0.035  # grasp point, from the held end
TIP_INSET = 0.05  # where the cube meets the stick, from the far end
REACH = STICK[0] - GRIP_INSET - TIP_INSET  # hand to cube contact, along the stick
FINGER_CLEARANCE = 0.07  # radius around a grasp point that the open fingers sweep on the way down
GRASP_DEPTH = 0.008  # grasp link below the stick's top, so the fingertips clear the table
STICK_CLEARANCE = 0.003  # stick above the table while dragging
GAP = 0.01  # between the lowered stick and the cube, whatever the cube's yaw
DRAG = (0.12, 0.30)  # range of cube-to-target distances
ARM_BASE = np.array(BASE_POSITION[:2])
HAND_REACH = (0.28, 0.72)  # horizontal distances from the arm base where the hand works near the table
LIFT = 0.08


@dataclass(frozen=True)
class Drag:
    """The stroke that pushes the cube onto the target: where the stick's contact point runs from and to,
    and the side of the cube the hand stays on (unit vector from the contact point to the hand)."""

    start: np.ndarray
    end: np.ndarray
    side: np.ndarray

    @classmethod
    def plan(cls, cube_xy, target_xy) -> "Drag | None":
        """The stroke whose hand positions stay closest to the arm base, or None if neither side is reachable."""
        direction = target_xy - cube_xy
        direction = direction / np.linalg.norm(direction)
        start = cube_xy - direction * (CUBE / np.sqrt(2) + STICK[1] / 2 + GAP)
        end = target_xy - direction * (CUBE / 2 + STICK[1] / 2)
        normal = np.array([-direction[1], direction[0]])
        best, best_score = None, np.inf
        for side in (normal, -normal):
            hands = np.stack([start, end]) + REACH * side
            score = np.linalg.norm(hands - ARM_BASE, axis=1).max()
            if within_reach(hands) and score < best_score:
                best, best_score = cls(start, end, side), score
        return best


def stick_grasp_points(centre, yaw) -> np.ndarray:
    """Table positions (2, 2) where either end of the stick lying at `centre`, `yaw` is grasped."""
    axis = np.array([np.cos(yaw), np.sin(yaw)])
    return centre[:2] + np.outer([1.0, -1.0], axis) * (STICK[0] / 2 - GRIP_INSET)


def stick_footprint(centre, yaw) -> list[tuple[float, float, float]]:
    """Discs (x, y, r) covering the stick lying on the table and the open fingers around either end, to keep
    other objects out of the way of the grasp."""
    axis = np.array([np.cos(yaw), np.sin(yaw)])
    body = [(*(centre[:2] + axis * t), STICK[1]) for t in np.linspace(-0.5, 0.5, 5) * (STICK[0] - STICK[1])]
    fingers = [(*p, FINGER_CLEARANCE) for p in stick_grasp_points(centre, yaw)]
    return body + fingers


def within_reach(points) -> bool:
    distances = np.linalg.norm(np.atleast_2d(points) - ARM_BASE, axis=1)
    return bool(distances.min() >= HAND_REACH[0] and distances.max() <= HAND_REACH[1])


def fold(angle: float) -> float:
    """An angle wrapped into [-pi, pi)."""
    return (angle + np.pi) % (2 * np.pi) - np.pi


@register
class ReachAndDrag(Task):
    name = "reach_and_drag"
    # training variations first, then the L2 ones (UNSEEN): a bare task name means a training one
    variations = {14: "teal", 18: "black", 5: "navy", 7: "cyan"}

    def instructions(self):
        c = self.param
        return [f"use the stick to drag the cube onto the {c} target",
                f"drag the cube onto the {c} square with the stick",
                f"grab the stick and pull the cube onto the {c} target",
                f"with the stick, push the cube to the {c} target"]

    def plan(self):
        c = self.param
        return LanguagePlan(((
            "move above the end of the stick", "grasp the stick", "lift the stick",
            "move the stick above the far side of the cube", "lower the stick behind the cube",
            f"drag the cube onto the {c} target",
        ),))

    # ------------------------------------------------------------------ scene
    def build(self, env, rng):
        world = env.world
        stick_pos, stick_yaw, spots = self._sample_layout(rng)
        world.add("stick", load_urdf(world, block_urdf(tuple(STICK), STICK_RGBA),
                                     tuple(stick_pos + [0, 0, STICK[2] / 2]), tuple(quat_from_yaw(stick_yaw))))
        cube_spot, *target_spots = spots
        world.add("cube", load_urdf(world, block_urdf((CUBE,) * 3, CUBE_RGBA), tuple(cube_spot + [0, 0, CUBE / 2]),
                                    tuple(quat_from_yaw(rng.uniform(-np.pi, np.pi)))))
        colours = [self.param, *rng.choice(palette({self.param, *UNSEEN}), size=DISTRACTORS, replace=False)]
        names = ["target", *(f"distractor{i}" for i in range(DISTRACTORS))]
        for name, colour, spot in zip(names, colours, target_spots):
            body = load_urdf(world, flat_target_urdf((TARGET, TARGET), rgba(colour)), (spot[0], spot[1], TARGET_Z),
                             tuple(quat_from_yaw(rng.uniform(-np.pi, np.pi))), fixed=True)
            pb.setCollisionFilterGroupMask(body, -1, 0, 0, physicsClientId=world.client)
            world.add(name, body, f"{colour} target")

    def _sample_layout(self, rng, max_tries: int = 200):
        """Stick pose and positions of the cube and the targets (named target first), such that the drag
        is long enough to mean something and the hand can make it."""
        (x0, y0), (x1, y1) = WORKSPACE
        for _ in range(max_tries):
            yaw = rng.uniform(-np.pi, np.pi)
            half = np.abs(np.array([np.cos(yaw), np.sin(yaw)])) * STICK[0] / 2
            stick = np.array([rng.uniform(x0 + half[0], x1 - half[0]), rng.uniform(y0 + half[1], y1 - half[1]),
                              TABLE_HEIGHT])
            if not within_reach(stick_grasp_points(stick, yaw)):
                continue
            spots = sample_positions(rng, [CUBE / np.sqrt(2)] + [TARGET / np.sqrt(2)] * (1 + DISTRACTORS),
                                     taken=stick_footprint(stick, yaw), margin=0.01)
            cube, target = spots[0][:2], spots[1][:2]
            if DRAG[0] <= np.linalg.norm(target - cube) <= DRAG[1] and Drag.plan(cube, target) is not None:
                return stick, yaw, spots
        raise SceneError("could not lay out a reachable drag")

    def success(self, env):
        cube, _ = env.world.pose("cube")
        target, target_quat = env.world.pose("target")
        offset = matrix_from_quat(target_quat).T @ (cube - target)
        return bool(np.all(np.abs(offset[:2]) < TARGET / 2) and cube[2] < TABLE_HEIGHT + CUBE)

    # ------------------------------------------------------------------ expert
    def expert(self, env):
        world, c = env.world, self.param
        stick_pos, stick_quat = world.pose("stick")
        cube, _ = world.pose("cube")
        target, _ = world.pose("target")
        drag = Drag.plan(cube[:2], target[:2])
        stick_yaw = yaw_of(stick_quat)
        axis = np.array([np.cos(stick_yaw), np.sin(stick_yaw), 0.0])
        grip = top_down_quat(stick_yaw + np.pi / 2)  # fingers across the stick
        # Hold the end that lets the wrist turn the stick across the drag without leaving its range: the
        # fingers' closing direction keeps its angle to the stick, and the far end must point from the hand
        # to the cube, so holding the other end turns the wrist by half a turn more.
        closing_minus_stick = yaw_of(grip) - np.pi / 2 - stick_yaw  # fingers close along the grasp frame's y
        closing_dragging = fold(np.arctan2(drag.side[1], drag.side[0]) + closing_minus_stick)
        held_end = 1.0 if abs(closing_dragging) <= np.pi / 2 else -1.0
        grasp = stick_pos + held_end * axis * (STICK[0] / 2 - GRIP_INSET) + [0, 0, STICK[2] / 2 - GRASP_DEPTH]
        objects = {"stick": grasp, "cube": cube, f"{c} target": target}
        reach, take, lift, carry, lower, pull = self.plan().steps
        yield from pick(grasp, grip, (reach, take, lift), objects, approach=LIFT)

        # The stick's pose across the drag: its +x axis along held_end * side, its contact point at drag.start.
        stick_yaw_dragging = float(np.arctan2(held_end * drag.side[1], held_end * drag.side[0]))
        centre = drag.start + drag.side * (STICK[0] / 2 - TIP_INSET)
        lowered = np.array([*centre, TABLE_HEIGHT + STICK_CLEARANCE + STICK[2] / 2])
        hand_in_stick = pb.multiplyTransforms(*pb.invertTransform(*world.pose("stick")), *env.robot.grasp_pose())

        def hand_for(stick_position):
            return pb.multiplyTransforms(stick_position, quat_from_yaw(stick_yaw_dragging), *hand_in_stick)

        down_pos, down_quat = hand_for(lowered)
        dragged_pos, dragged_quat = hand_for(lowered + [*(drag.end - drag.start), 0.0])
        yield keyframe(up(down_pos, LIFT), down_quat, False, carry, objects)
        yield keyframe(down_pos, down_quat, False, lower, objects, ignore_collisions=True)
        yield keyframe(dragged_pos, dragged_quat, False, pull, objects, ignore_collisions=True)
