"""The grocery and safe variations beyond training (L2 new items and the cube, L3 top shelf, L4 all groceries):
the scripted expert solves them, the success check is not fooled by the untouched scene, and the training
scenes of put_groceries_in_cupboard never show an L2 item."""

import numpy as np
import pytest

from clap_core.tasks.env import TaskEnv
from clap_core.tasks.levels import TRAIN
from clap_core.tasks.put_groceries_in_cupboard import UNSEEN

SEEDS = range(1000, 1003)
MAX_KEYFRAMES = 25
VARIATIONS = ("put_groceries_in_cupboard+7", "put_groceries_in_cupboard+8", "put_cube_in_safe+0",
              "put_money_in_safe+2", "put_all_groceries_in_cupboard+0")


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
    starts = [i == 0 or keyframes[i - 1].step != kf.step for i, kf in enumerate(keyframes)]
    assert tuple(kf.step for kf, start in zip(keyframes, starts) if start) == plan.steps
    # steps repeat across sub-tasks ("move the gripper back out..."): match sub-tasks by the step's place
    subtask_of_step = [i for i, sub in enumerate(plan.subtasks) for _ in sub]
    step_index = np.cumsum(starts) - 1
    assert [kf.subtask for kf in keyframes] == [subtask_of_step[i] for i in step_index]
    env.close()


@pytest.mark.parametrize("variation", [v for v in TRAIN if v.startswith("put_groceries_in_cupboard+")])
def test_training_scenes_never_show_l2_groceries(variation, small_env_config):
    env = TaskEnv(variation, small_env_config)
    for seed in range(20):
        env.reset(seed)
        shown = set(UNSEEN) & set(env.world.bodies)
        assert not shown, f"{variation} seed {seed} shows {shown}"
    env.close()
