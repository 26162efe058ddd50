"""Every variation of every level: the scripted expert solves it within the protocol's 25 actions, the
success check is not fooled by the untouched scene, and the keyframes follow the language plan (checked on
each variation's first seed, in the same run: an expert episode is most of this suite's time)."""

import pytest

from clap_core.tasks.env import TaskEnv
from clap_core.tasks.levels import L2, L3, L4, TRAIN
from clap_core.tasks.registry import make_task

MAX_KEYFRAMES = 25  # GemBench's step limit
# Test seeds, apart from the protocol's evaluation seeds; training variations get more of them. The full sweep
# (10 scenes of every variation) is bench/expert_benchmark.sh's: here an expert episode is most of the suite's time.
SEEDS = {**{v: range(1000, 1003) for v in TRAIN}, **{v: range(1000, 1002) for v in L2 + L3 + L4}}


def run_expert(env) -> list:
    keyframes = []
    for kf in env.task.expert(env):
        result = env.step(kf.action)
        assert result.ok, f"{env.task.id} seed {env.seed}: {kf.step!r} failed: {result.reason}"
        keyframes.append(kf)
    return keyframes


@pytest.mark.parametrize("variation", list(SEEDS))
def test_expert_solves_variation_following_its_language_plan(variation, small_env_config):
    """On every seed: no success before acting, the expert's keyframes within the step limit, success on at
    least 95% of the seeds; on the first seed the keyframes' step instructions are the plan's steps in order,
    each tagged with its sub-task, and each names its task-related objects."""
    env = TaskEnv(variation, small_env_config)
    solved = []
    for seed in SEEDS[variation]:
        env.reset(seed)
        assert not env.success(), f"{variation} seed {seed}: success before any action"
        keyframes = run_expert(env)
        assert len(keyframes) <= MAX_KEYFRAMES, f"{variation} seed {seed}: {len(keyframes)} keyframes"
        solved.append(env.success())
        if len(solved) == 1:
            assert_follows_plan(env, keyframes)
    env.close()
    assert sum(solved) / len(solved) >= 0.95, f"{variation}: the expert succeeded on {sum(solved)}/{len(solved)} seeds"


def assert_follows_plan(env, keyframes) -> None:
    tagged = [(kf.subtask, kf.step) for kf in keyframes]
    seen = [t for i, t in enumerate(tagged) if i == 0 or tagged[i - 1] != t]
    plan = env.task.plan()
    assert seen == [(i, step) for i, sub in enumerate(plan.subtasks) for step in sub], f"{env.task.id} seed {env.seed}"
    assert all(kf.objects for kf in keyframes), "every keyframe names its task-related objects"


@pytest.mark.parametrize("variation", list(SEEDS))
def test_instructions_are_paraphrased(variation):
    instructions = make_task(variation).instructions()
    assert len(instructions) >= 3 and len(set(instructions)) == len(instructions)


@pytest.mark.parametrize("variation, seed", [("put_groceries_in_cupboard+0", 7012), ("put_groceries_in_cupboard+0", 2000)])
def test_straight_insertions_that_ran_into_the_wrist_limits(variation, seed, small_env_config):
    """Scenes where carrying a grocery into the cupboard failed: IK lost the fast-turning redundant wrist
    joints at the default waypoint spacing (7012; the planner now halves such steps), or the carry ended at
    the wrist's limit, leaving no room for the push in (2000; planned goals now keep a margin)."""
    env = TaskEnv(variation, small_env_config)
    env.reset(seed)
    run_expert(env)
    assert env.success()
    env.close()
