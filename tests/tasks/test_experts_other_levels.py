"""L2 colour variations and L4 long-horizon tasks: the scripted expert solves them, the success check is
not fooled by the untouched scene, and the training scenes never show an L2 colour."""

import numpy as np
import pybullet as pb
import pytest

from clap_core.sim.action import Action
from clap_core.tasks.colors import rgba
from clap_core.tasks.env import TaskEnv
from clap_core.tasks.levels import L2, TRAIN
from clap_core.tasks.push_button import cap_top, press
from clap_core.tasks.registry import make_task

SEEDS = range(1000, 1003)
MAX_KEYFRAMES = 25
COLOUR_TASKS = ("push_button", "pick_and_lift", "pick_up_cup", "stack_blocks", "slide_block_to_color_target")
L2_COLOURS = tuple(v for v in L2 if v.partition("+")[0] in COLOUR_TASKS)
L4_TASKS = ("push_buttons4+1", "push_buttons4+2", "push_buttons4+3", "tower4+1", "tower4+3",
            "stack_cups+0", "stack_cups+3")
VARIATIONS = L2_COLOURS + L4_TASKS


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


def scene_colours(env) -> np.ndarray:
    """RGB of every visual shape of the task's bodies (not the robot, table and textured floor of every scene)."""
    c = env.world.client
    bodies = [body for name, body in env.world.bodies.items() if name not in ("robot", "table", "floor")]
    return np.array([shape[7][:3] for body in bodies for shape in pb.getVisualShapeData(body, physicsClientId=c)])


@pytest.mark.parametrize("task", COLOUR_TASKS)
def test_training_scenes_never_show_l2_colours(task, small_env_config):
    unseen = np.array([rgba(make_task(v).param)[:3] for v in L2_COLOURS if v.partition("+")[0] == task])
    for variation in (v for v in TRAIN if v.partition("+")[0] == task):
        env = TaskEnv(variation, small_env_config)
        for seed in range(10):
            env.reset(seed)
            colours = scene_colours(env)
            shown = np.abs(colours[:, None] - unseen[None]).max(axis=2) < 1e-3
            assert not shown.any(), f"{variation} seed {seed} shows an L2 colour"
        env.close()


def test_push_buttons4_fails_when_the_order_is_wrong(small_env_config):
    """The named buttons all down, but pressed last to first."""
    env = TaskEnv("push_buttons4+2", small_env_config)
    env.reset(0)
    task = env.task
    for colour in reversed(task.param):
        top = cap_top(env, f"{colour}_button", task.caps[colour])
        for kf in press(top, ("move", "press"), {}):
            assert env.step(kf.action).ok
        gripper, quat = env.robot.grasp_pose()
        assert env.step(Action(gripper + [0, 0, 0.05], quat, False, True)).ok  # off the cap
    assert task.press_order == list(reversed(task.param))
    assert not env.success()
    env.close()
