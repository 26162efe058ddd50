"""L3 door and box variations (new instances, the reverse actions) and the L4 shoe box: the scripted expert
solves them, the success check is not fooled by the untouched scene, and the new instances differ from
the trained ones."""

import numpy as np
import pybullet as pb
import pytest

from clap_core.tasks.env import TaskEnv

SEEDS = range(1000, 1003)
MAX_KEYFRAMES = 25
VARIATIONS = ("open_door2+0", "open_box2+0", "close_door+0", "close_box+0", "take_shoes_out_of_box+0")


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


def test_shoe_box_plan_has_a_subtask_per_shoe():
    env = TaskEnv("take_shoes_out_of_box+0")
    assert len(env.task.plan().subtasks) == 3
    env.close()


def moving_part(env, task_body: str, link: str) -> tuple[np.ndarray, set]:
    """The collision box extents of a body's moving link (its own frame, so placement does not matter) and
    the colours of the body's visual shapes."""
    world = env.world
    body = world.bodies[task_body]
    index = next(j for j in range(pb.getNumJoints(body, physicsClientId=world.client))
                 if pb.getJointInfo(body, j, physicsClientId=world.client)[12].decode() == link)
    box = pb.getCollisionShapeData(body, index, physicsClientId=world.client)[0]
    colours = {tuple(np.round(v[7], 3)) for v in pb.getVisualShapeData(body, physicsClientId=world.client)}
    return np.asarray(box[3]), colours


@pytest.mark.parametrize("trained, instance, body, link", [
    ("open_door+0", "open_door2+0", "door", "leaf"),
    ("open_box+0", "open_box2+0", "box", "lid"),
])
def test_new_instance_measures_and_looks_different(trained, instance, body, link, small_env_config):
    parts = []
    for variation in (trained, instance):
        env = TaskEnv(variation, small_env_config)
        env.reset(0)
        parts.append(moving_part(env, body, link))
        env.close()
    (trained_size, trained_colours), (size, colours) = parts
    assert np.abs(size - trained_size).max() > 0.04
    assert not trained_colours & colours
