"""SE(3) augmentation of a training sample: one random rigid motion (a yaw about the vertical axis through
a pivot, then a translation) that the sample applies to its cloud, keypoint, target action, objects and
gripper pose together, so that it stays physically the same scene seen from elsewhere.

    transform = random_transform(rng, config, action)   # redrawn while the action would leave the bounds
    cloud, action = transform.apply(cloud), transform.apply_action(action)
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import torch

from ..sim.action import Action, canonical_quaternion
from ..sim.transforms import matrix_from_quat, quat_from_matrix, rot_z
from ..sim.world import SCENE_BOUNDS
from .views import ArrayLike, Bounds


@dataclass(frozen=True)
class AugmentConfig:
    """RVT-2's ranges: translation within +-12.5 cm per axis and yaw within +-45 deg, about the vertical
    axis through the scene centre. A draw that would move the action out of `bounds` is redrawn, up to
    `tries` times, after which the sample is left as it is."""

    max_translation: tuple[float, float, float] = (0.125, 0.125, 0.125)
    max_yaw_deg: float = 45.0
    bounds: Bounds = SCENE_BOUNDS
    tries: int = 10


@dataclass(frozen=True)
class RigidTransform:
    """p' = rotation @ (p - pivot) + pivot + translation."""

    rotation: np.ndarray  # (3, 3)
    translation: np.ndarray  # (3,)
    pivot: np.ndarray  # (3,)

    @classmethod
    def identity(cls) -> "RigidTransform":
        return cls(np.eye(3), np.zeros(3), np.zeros(3))

    def apply(self, points: ArrayLike) -> ArrayLike:
        """(..., 3) numpy or torch; NaN padding stays NaN."""
        rotation, offset = self.rotation, self.pivot + self.translation - self.rotation @ self.pivot
        if isinstance(points, torch.Tensor):
            rotation, offset = (torch.as_tensor(x, dtype=points.dtype, device=points.device)
                                for x in (rotation, offset))
        return points @ rotation.T + offset

    def apply_pose(self, pose: np.ndarray) -> np.ndarray:
        """A pose (7,): position, then quaternion xyzw (e.g. the gripper's), moved and rotated."""
        pose = np.asarray(pose, dtype=np.float64)
        return np.concatenate([self.apply(pose[:3]), canonical_quaternion(
            quat_from_matrix(self.rotation @ matrix_from_quat(pose[3:])))])

    def apply_action(self, action: Action) -> Action:
        """Position moved and orientation rotated (the quaternion kept with w >= 0)."""
        pose = self.apply_pose(np.concatenate([action.position, action.quaternion]))
        return Action(tuple(pose[:3]), tuple(pose[3:]), action.gripper_open, action.ignore_collisions)


def random_transform(rng: np.random.Generator, config: AugmentConfig = AugmentConfig(),
                     action: Action | None = None) -> RigidTransform:
    """A yaw and translation drawn uniformly in the configured ranges, redrawn while `action` would leave
    the bounds."""
    lower, upper = (np.asarray(b, dtype=np.float64) for b in config.bounds)
    pivot = (lower + upper) / 2
    limit = np.asarray(config.max_translation, dtype=np.float64)
    for _ in range(config.tries):
        yaw = np.radians(rng.uniform(-config.max_yaw_deg, config.max_yaw_deg))
        transform = RigidTransform(rot_z(yaw), rng.uniform(-limit, limit), pivot)
        if action is None:
            return transform
        moved = transform.apply(np.asarray(action.position))
        if np.all((lower <= moved) & (moved <= upper)):
            return transform
    return RigidTransform.identity()

