"""Orientations as RVT-2 predicts them: Euler angles about the fixed x, then y, then z axes (R = Rz Ry Rx),
each shifted to [0, 360) degrees and rounded to one of `bins` classes, the last class wrapping round to 0.

Batched torch, quaternions xyzw; quaternions that come back have w >= 0 (the project's convention)."""

from __future__ import annotations

import torch

BINS = 72  # 5 degrees a class, as RVT-2


def matrix_from_quaternion(q: torch.Tensor) -> torch.Tensor:
    """(..., 4) xyzw -> (..., 3, 3)."""
    x, y, z, w = torch.nn.functional.normalize(q, dim=-1).unbind(-1)
    rows = [1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w),
            2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w),
            2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)]
    return torch.stack(rows, dim=-1).view(*q.shape[:-1], 3, 3)


def euler_from_quaternion(q: torch.Tensor, lock_degrees: float = 1e-6) -> torch.Tensor:
    """(..., 4) -> (..., 3) radians, x and z in (-pi, pi], y in [-pi/2, pi/2]. In gimbal lock (y = +-90 deg)
    only x - z or x + z is defined: within `lock_degrees` of it y is snapped to +-90 deg and x to 0, as
    RVT-2's `gimble_fix` steers it (one mode for the network to learn)."""
    m = matrix_from_quaternion(q.double())
    pitch = torch.asin((-m[..., 2, 0]).clamp(-1, 1))
    locked = pitch.abs() >= torch.pi / 2 - torch.deg2rad(torch.tensor(lock_degrees, dtype=pitch.dtype))
    pitch = torch.where(locked, torch.sign(pitch) * torch.pi / 2, pitch)
    roll = torch.where(locked, torch.zeros_like(pitch), torch.atan2(m[..., 2, 1], m[..., 2, 2]))
    yaw = torch.where(locked, torch.atan2(-m[..., 0, 1], m[..., 1, 1]), torch.atan2(m[..., 1, 0], m[..., 0, 0]))
    return torch.stack([roll, pitch, yaw], dim=-1).to(q.dtype)


def quaternion_from_euler(euler: torch.Tensor) -> torch.Tensor:
    """(..., 3) radians (R = Rz Ry Rx) -> (..., 4) xyzw with w >= 0."""
    half = euler / 2
    cx, cy, cz = torch.cos(half).unbind(-1)
    sx, sy, sz = torch.sin(half).unbind(-1)
    q = torch.stack([sx * cy * cz - cx * sy * sz, cx * sy * cz + sx * cy * sz,
                     cx * cy * sz - sx * sy * cz, cx * cy * cz + sx * sy * sz], dim=-1)
    return torch.where(q[..., 3:] < 0, -q, q)


def quaternion_to_bins(q: torch.Tensor, bins: int = BINS) -> torch.Tensor:
    """(..., 4) -> (..., 3) long class per axis in [0, bins). A pitch that rounds to +-90 deg is locked there
    (x = 0), so that the classes of a class's own orientation are that class."""
    degrees = torch.rad2deg(euler_from_quaternion(q.double(), lock_degrees=180 / bins)) + 180
    return torch.round(degrees * bins / 360).long() % bins


def bins_to_quaternion(classes: torch.Tensor, bins: int = BINS) -> torch.Tensor:
    """(..., 3) classes -> (..., 4) float32 xyzw, w >= 0: the orientation at each class's centre."""
    radians = torch.deg2rad(classes.double() * (360 / bins) - 180)
    return quaternion_from_euler(radians).float()


def rotation_error_degrees(a: torch.Tensor, b: torch.Tensor) -> torch.Tensor:
    """(..., 4), (..., 4) -> (...,) the angle of the rotation between them, in degrees (q and -q agree)."""
    dot = (torch.nn.functional.normalize(a.double(), dim=-1) * torch.nn.functional.normalize(b.double(), dim=-1)).sum(-1)
    return torch.rad2deg(2 * torch.acos(dot.abs().clamp(max=1))).float()

