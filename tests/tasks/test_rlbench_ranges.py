"""RLBench's placement ranges and box thresholds: the articulated objects stand at yaws spread over RLBench's
base_rotation_bounds, open_box needs the lid past upright, close_box starts from a lid thrown back."""

import numpy as np
import pybullet as pb
import pytest

from clap_core.sim.transforms import yaw_of
from clap_core.tasks.env import TaskEnv

SEEDS = range(8)


def placed_yaws(variation: str, body: str, config) -> np.ndarray:
    env = TaskEnv(variation, config)
    yaws = []
    for seed in SEEDS:
        env.reset(seed)
        yaws.append(yaw_of(env.world.pose(body)[1]))
    env.close()
    return np.degrees(yaws)


@pytest.mark.parametrize("variation, body, bound", [
    ("close_fridge+0", "fridge", 45.0), ("close_door+0", "door", 45.0), ("toilet_seat_up+0", "toilet", 45.0),
    ("close_grill+0", "grill", 90.0), ("close_microwave+0", "microwave", 22.5), ("open_box+0", "box", 22.5),
])
def test_yaw_spreads_over_rlbench_bounds(variation, body, bound, small_env_config):
    """Within +-bound, spread over more than half of its span, and out towards the bound (beyond the 20 degrees
    this project used before for all of them): the redraws of infeasible placements leave the range wide."""
    yaws = placed_yaws(variation, body, small_env_config)
    assert np.all(np.abs(yaws) <= bound + 1e-6)
    assert yaws.max() - yaws.min() > bound and np.abs(yaws).max() > 0.6 * bound, f"{variation}: {np.round(yaws, 1)}"


def set_lid(env, degrees: float) -> None:
    box = env.task.box
    pb.resetJointState(box.body, box.lid, np.radians(degrees), physicsClientId=env.world.client)


def test_open_box_needs_the_lid_past_upright(small_env_config):
    env = TaskEnv("open_box+0", small_env_config)
    env.reset(0)
    set_lid(env, 80.0)
    assert not env.success()
    set_lid(env, 95.0)
    assert env.success()
    env.close()


def test_close_box_starts_thrown_back_and_the_lid_stays_there(small_env_config):
    env = TaskEnv("close_box+0", small_env_config)
    for seed in range(3):
        env.reset(seed)  # reset lets the scene settle: the lid rests where friction and its stop hold it
        assert 140.0 <= np.degrees(env.task.box.angle(env.world)) <= 150.5
    env.close()


def test_take_shoes_succeeds_with_the_lid_short_of_open_boxs_threshold(small_env_config):
    """RLBench's take_shoes_out_of_box checks only the shoes and an empty gripper; this project also wants the lid
    left open, but at its own, lower angle: its expert lifts the lid only to upright."""
    env = TaskEnv("take_shoes_out_of_box+0", small_env_config)
    env.reset(0)
    task, client = env.task, env.world.client
    for shoe, spot in zip(task.shoes, task.set_down_at):
        pb.resetBasePositionAndOrientation(shoe, spot.tolist(), env.world.pose(shoe)[1], physicsClientId=client)
    set_lid(env, 85.0)
    env.world.step(60)
    assert env.success()
    set_lid(env, 30.0)
    env.world.step(1)
    assert not env.success()
    env.close()
