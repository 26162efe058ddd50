import math

import numpy as np
import pytest
import torch

from clap_core.actor.rotation import (bins_to_quaternion, euler_from_quaternion, matrix_from_quaternion,
                                      quaternion_from_euler, quaternion_to_bins, rotation_error_degrees)
from clap_core.sim.transforms import matrix_from_quat

HALF_BIN = 2.5  # degrees


def random_quaternions(n, seed=0):
    q = torch.as_tensor(np.random.default_rng(seed).normal(size=(n, 4)))
    return torch.nn.functional.normalize(q, dim=-1)


def wrapped_degrees(a, b):
    return (a - b + 180) % 360 - 180


def test_matrix_matches_the_simulator_convention():
    q = random_quaternions(5)
    expected = np.stack([matrix_from_quat(x) for x in q.numpy()])
    np.testing.assert_allclose(matrix_from_quaternion(q).numpy(), expected, atol=1e-12)


def test_euler_round_trip_and_w_non_negative():
    q = random_quaternions(2000)
    back = quaternion_from_euler(euler_from_quaternion(q))
    assert (back[:, 3] >= 0).all()
    assert rotation_error_degrees(q, back).max() < 1e-4


def test_bins_and_quaternions_convert_both_ways_within_one_bin():
    q = random_quaternions(20000, seed=1)
    classes = quaternion_to_bins(q)
    assert classes.min() >= 0 and classes.max() < 72
    centre = bins_to_quaternion(classes)
    assert (centre[:, 3] >= 0).all()
    # each class's own orientation has that class, and a quaternion lies within half a bin per axis of it
    assert torch.equal(quaternion_to_bins(centre), classes)
    assert rotation_error_degrees(q, centre).max() <= 3 * HALF_BIN
    euler = torch.rad2deg(euler_from_quaternion(q))
    unlocked = euler[:, 1].abs() < 90 - HALF_BIN
    error = wrapped_degrees(euler, classes.double() * 5 - 180)[unlocked].abs()
    assert error.max() <= HALF_BIN + 1e-6


@pytest.mark.parametrize("roll", [179.0, -179.0, 180.0])
def test_angles_near_plus_minus_180_wrap_to_class_0(roll):
    q = quaternion_from_euler(torch.deg2rad(torch.tensor([[roll, 10.0, -178.0]], dtype=torch.float64)))
    assert quaternion_to_bins(q).tolist() == [[0, 38, 0]]


def test_rotation_error_ignores_the_quaternion_sign():
    q = random_quaternions(3)
    assert rotation_error_degrees(q, -q).max() < 1e-3
    quarter = torch.tensor([[0.0, 0.0, math.sin(math.pi / 4), math.cos(math.pi / 4)]])
    assert rotation_error_degrees(quarter, torch.tensor([[0.0, 0.0, 0.0, 1.0]])).item() == pytest.approx(90, abs=1e-4)
