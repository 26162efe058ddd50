"""The drawer variations of L3 and L4: the scripted expert solves them, within the keyframe budget, the success
check is not fooled by the untouched scene, and the keyframes follow the language plan and its sub-tasks."""

import pytest

from clap_core.tasks.env import TaskEnv

SEEDS = range(1000, 1003)
MAX_KEYFRAMES = 25
VARIATIONS = ("open_drawer+1", "open_drawer2+0", "open_drawer3+0", "open_drawer_long+0", "open_drawer_long+1",
              "open_drawer_long+2", "open_drawer_long+3", "close_drawer+0", "put_items_in_drawer+0",
              "put_items_in_drawer+2", "put_items_in_drawer+4")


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
    """The keyframes' step instructions are the plan's steps in order, each tagged with its sub-task."""
    env = TaskEnv(variation, small_env_config)
    env.reset(0)
    _, keyframes = run_expert(env)
    plan = env.task.plan()
    seen = [kf.step for i, kf in enumerate(keyframes) if i == 0 or keyframes[i - 1].step != kf.step]
    assert tuple(seen) == plan.steps
    subtask_of = {step: i for i, sub in enumerate(plan.subtasks) for step in sub}
    assert [kf.subtask for kf in keyframes] == [subtask_of[kf.step] for kf in keyframes]
    env.close()


def test_items_left_on_the_table_are_not_in_the_drawer(small_env_config):
    """put_items_in_drawer: the drawer pulled open is not enough, the items must be in it."""
    env = TaskEnv("put_items_in_drawer+0", small_env_config)
    env.reset(0)
    for kf in env.task.expert(env):  # the first sub-task only: open the drawer
        if kf.subtask > 0:
            break
        assert env.step(kf.action).ok
    assert env.task.cabinet.opening(env.task.drawer) > 0.13
    assert not env.success()
    env.close()
