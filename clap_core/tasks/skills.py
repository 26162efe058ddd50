"""Keyframe building blocks shared by the scripted experts: reach, grasp, lift, place, press."""

from __future__ import annotations

import numpy as np

from ..sim.action import Action
from ..sim.robot import TOP_DOWN
from ..sim.transforms import matrix_from_quat
from .base import Keyframe

Objects = dict[str, tuple[float, float, float]]


def keyframe(position, quat, gripper_open: bool, step: str, objects: Objects, ignore_collisions: bool = False,
             subtask: int = 0) -> Keyframe:
    return Keyframe(Action(tuple(position), tuple(quat), gripper_open, ignore_collisions), step,
                    {k: tuple(float(x) for x in v) for k, v in objects.items()}, subtask)


def wrist_central(closing) -> np.ndarray:
    """Of a closing direction's two senses (the fingers are symmetric), the one nearer the home pose's: the
    last wrist joint then stays mid-range, top-down or pointing forward, with no roll in between."""
    closing = np.asarray(closing, dtype=np.float64)
    return closing if np.dot(closing, matrix_from_quat(TOP_DOWN)[:, 1]) >= 0 else -closing


def up(position, dz: float) -> np.ndarray:
    return np.asarray(position, dtype=np.float64) + np.array([0.0, 0.0, dz])


def pick(grasp_position, quat, steps: tuple[str, str, str], objects: Objects, approach: float = 0.10,
         lift: float = 0.15, subtask: int = 0) -> list[Keyframe]:
    """Reach above (collision-checked), descend and close, lift straight up."""
    reach, grasp, raise_ = steps
    return [
        keyframe(up(grasp_position, approach), quat, True, reach, objects, False, subtask),
        keyframe(grasp_position, quat, False, grasp, objects, True, subtask),
        keyframe(up(grasp_position, lift), quat, False, raise_, objects, True, subtask),
    ]


def place(release_position, quat, steps: tuple[str, str], objects: Objects, approach: float = 0.10,
          retreat: float = 0.10, subtask: int = 0) -> list[Keyframe]:
    """Carry above the spot, descend and open, back off upwards."""
    carry, release = steps
    return [
        keyframe(up(release_position, approach), quat, False, carry, objects, False, subtask),
        keyframe(release_position, quat, True, release, objects, True, subtask),
        keyframe(up(release_position, retreat), quat, True, release, objects, True, subtask),
    ]
