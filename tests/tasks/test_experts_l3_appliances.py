"""L3 appliance variations (new instances, the other action on a trained part, new categories): the
scripted expert solves them, the success check is not fooled by the untouched scene, the keyframes follow
the plan, the new instances differ from the trained ones and the reverse actions use the trained ones."""

import numpy as np
import pytest

from clap_core.tasks.env import TaskEnv
from clap_core.tasks.registry import make_task

SEEDS = range(1000, 1003)
MAX_KEYFRAMES = 25
VARIATIONS = ("close_fridge2+0", "close_microwave2+0", "close_laptop_lid2+0", "open_fridge+0",
              "open_microwave+0", "open_laptop_lid+0", "toilet_seat_up+0", "close_grill+0")
NEW_INSTANCES = {"close_fridge2+0": "close_fridge+0", "close_microwave2+0": "close_microwave+0",
                 "close_laptop_lid2+0": "close_laptop_lid+0"}
REVERSE_ACTIONS = {"open_fridge+0": "close_fridge+0", "open_microwave+0": "close_microwave+0",
                   "open_laptop_lid+0": "close_laptop_lid+0"}


def run_expert(env) -> tuple[bool, list]:
    keyframes = []
    for kf in env.task.expert(env):
        result = env.step(kf.action)
        assert result.ok, f"{env.task.id} seed {env.seed}: {kf.step!r} failed: {result.reason}"
        keyframes.append(kf)
    return env.success(), keyframes


@pytest.mark.parametrize("variation", VARIATIONS)
def test_expert_solves_variation(variation, small_env_config):
    env = TaskEnv(variation, small_env_config)
    for seed in SEEDS:
        env.reset(seed)
        assert not env.success(), f"{variation} seed {seed}: success before any action"
        solved, keyframes = run_expert(env)
        assert solved, f"{variation} seed {seed}: the expert did not succeed"
        assert len(keyframes) <= MAX_KEYFRAMES
    env.close()


@pytest.mark.parametrize("variation", VARIATIONS)
def test_expert_steps_follow_language_plan(variation, small_env_config):
    env = TaskEnv(variation, small_env_config)
    env.reset(0)
    _, keyframes = run_expert(env)
    seen = [kf.step for i, kf in enumerate(keyframes) if i == 0 or keyframes[i - 1].step != kf.step]
    assert tuple(seen) == env.task.plan().steps
    env.close()


@pytest.mark.parametrize("variation", VARIATIONS)
def test_instructions_are_paraphrased(variation):
    instructions = make_task(variation).instructions()
    assert len(instructions) >= 3 and len(set(instructions)) == len(instructions)


@pytest.mark.parametrize("new, trained", NEW_INSTANCES.items())
def test_new_instance_differs_from_trained_one(new, trained):
    a, b = make_task(new).appliance, make_task(trained).appliance
    assert a.name == b.name  # the same kind of appliance...
    assert np.abs(np.subtract(a.size, b.size)).max() > 0.02  # ...clearly larger or smaller
    assert a.urdf != b.urdf


@pytest.mark.parametrize("reverse, trained", REVERSE_ACTIONS.items())
def test_reverse_action_uses_the_trained_part(reverse, trained):
    """The other action on a trained part: the same asset, starting shut instead of open."""
    assert make_task(reverse).appliance == make_task(trained).appliance
    assert make_task(reverse).initial_angle == (0.0, 0.0)
