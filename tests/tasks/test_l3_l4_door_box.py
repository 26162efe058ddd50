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


# close_door's door at two seeds whose first placements are redrawn (six and two draws), as the scene build
# placed it before its feasibility check was made faster (issue 31): the same seed must keep giving the same scene
CLOSE_DOOR_SCENES = {
    0: ((0.483486, 0.03124, 1.0825), (0.0, 0.0, 0.090499, 0.995897), 0.865543),
    4: ((0.477485, -0.020136, 1.0825), (0.0, 0.0, 0.234897, 0.97202), 0.774284),
}


def test_close_door_keeps_the_scene_of_each_seed(small_env_config):
    env = TaskEnv("close_door+0", small_env_config)
    for seed, (position, quaternion, leaf_angle) in CLOSE_DOOR_SCENES.items():
        env.reset(seed)
        door_position, door_quaternion = env.world.pose("door")
        np.testing.assert_allclose(door_position, position, atol=1e-6)
        np.testing.assert_allclose(door_quaternion, quaternion, atol=1e-6)
        assert env.task.door.angle(env.world) == pytest.approx(leaf_angle, abs=1e-6)
    env.close()
