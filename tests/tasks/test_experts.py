"""Every training variation: the scripted expert solves it, and the success check is not fooled by
the untouched scene."""

import pytest

from clap_core.tasks.env import TaskEnv
from clap_core.tasks.levels import TRAIN

SEEDS = range(1000, 1006)  # test seeds, apart from the protocol's evaluation seeds


def run_expert(env):
    for kf in env.task.expert(env):
        result = env.step(kf.action)
        assert result.ok, f"{env.task.id} seed {env.seed}: {kf.step!r} failed: {result.reason}"
    return env.success()


@pytest.mark.parametrize("variation", TRAIN)
def test_expert_solves_training_variation(variation, small_env_config):
    env = TaskEnv(variation, small_env_config)
    results = []
    for seed in SEEDS:
        env.reset(seed)
        assert not env.success(), f"{variation} seed {seed}: success before any action"
        results.append(run_expert(env))
    env.close()
    assert sum(results) / len(results) >= 0.95, f"{variation}: expert succeeded on {sum(results)}/{len(results)} seeds"


@pytest.mark.parametrize("variation", TRAIN)
def test_expert_steps_follow_language_plan(variation, small_env_config):
    """The keyframes' step instructions are the language plan's steps, in order."""
    env = TaskEnv(variation, small_env_config)
    env.reset(0)
    seen = []
    for kf in env.task.expert(env):
        if not seen or seen[-1] != kf.step:
            seen.append(kf.step)
        assert env.step(kf.action).ok
    assert tuple(seen) == env.task.plan().steps
    env.close()
