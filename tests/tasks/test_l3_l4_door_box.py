"""L3 door and box instances differ from the trained ones; the L4 shoe box has a sub-task per shoe."""

import numpy as np
import pybullet as pb
import pytest

from clap_core.tasks.env import TaskEnv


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
