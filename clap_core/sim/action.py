"""The keyframe action every policy emits and the motion planner executes."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


def canonical_quaternion(quat_xyzw) -> np.ndarray:
    """Unit quaternion (x, y, z, w) with w >= 0, the project's convention."""
    q = np.asarray(quat_xyzw, dtype=np.float64)
    q = q / np.linalg.norm(q)
    return -q if q[3] < 0 else q


@dataclass(frozen=True)
class Action:
    """Target gripper pose (world frame, metres), gripper open flag and ignore-collisions flag."""

    position: tuple[float, float, float]
    quaternion: tuple[float, float, float, float]
    gripper_open: bool
    ignore_collisions: bool = False

    def __post_init__(self):
        # a NaN or infinite target would hang the IK; a wrong shape would be read as another pose
        for name, size in (("position", 3), ("quaternion", 4)):
            values = np.asarray(getattr(self, name), dtype=np.float64)
            if values.shape != (size,) or not np.isfinite(values).all():
                raise ValueError(f"an action's {name} is {size} finite numbers, got {getattr(self, name)!r}")
        if not np.linalg.norm(self.quaternion) > 1e-6:
            raise ValueError(f"an action's quaternion has no direction: {self.quaternion!r}")
        object.__setattr__(self, "position", tuple(float(v) for v in self.position))
        object.__setattr__(self, "quaternion", tuple(float(v) for v in canonical_quaternion(self.quaternion)))
        object.__setattr__(self, "gripper_open", bool(self.gripper_open))
        object.__setattr__(self, "ignore_collisions", bool(self.ignore_collisions))

    def moved_to(self, position) -> "Action":
        """The same orientation and flags at another position."""
        return Action(tuple(position), self.quaternion, self.gripper_open, self.ignore_collisions)

    def to_array(self) -> np.ndarray:
        """9 numbers: xyz, quaternion xyzw, gripper open, ignore collisions."""
        return np.array(
            [*self.position, *self.quaternion, float(self.gripper_open), float(self.ignore_collisions)],
            dtype=np.float64,
        )

    @classmethod
    def from_array(cls, values) -> "Action":
        v = np.asarray(values, dtype=np.float64)
        if v.shape != (9,):
            raise ValueError(f"an action array has 9 numbers, got shape {v.shape}")
        return cls(tuple(v[:3]), tuple(v[3:7]), v[7] > 0.5, v[8] > 0.5)
