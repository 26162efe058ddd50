"""The gymnasium API over TaskEnv: every variation registered, gymnasium's own checker, and the episode's end."""

import warnings

import gymnasium
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

from clap_core.tasks.env import EnvConfig, TaskEnv
from clap_core.sim.cameras import CameraConfig
from clap_core.tasks.gym_env import SCENE_HIGH, SCENE_LOW, ClapGymEnv, gym_id
from clap_core.tasks.registry import all_variations

SIZE = 32  # check_env resets 13 times and renders 17 observations: small images


def test_every_variation_is_registered():
    ids = {spec_id for spec_id in gymnasium.registry if spec_id.startswith("clap/")}
    assert ids == {gym_id(v) for v in all_variations()} and len(ids) == 92
    env = gymnasium.make("clap/open_drawer-0", image_size=SIZE)
    assert env.unwrapped.task_env.task.id == "open_drawer+0"
    assert env.observation_space["rgb"].shape == (4, SIZE, SIZE, 3)
    env.close()


@pytest.mark.parametrize("variation", ["push_button+0", "push_button+13", "close_drawer+0", "push_buttons4+1"])  # L1-L4
def test_passes_gymnasiums_env_checker(variation):
    env = gymnasium.make(gym_id(variation), image_size=SIZE, view_size=SIZE if variation == "push_button+0" else None)
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        check_env(env.unwrapped)
    env.close()
    # metres in the scene cube, as every policy of the project writes them, rather than a normalised box
    unexpected = [str(w.message) for w in caught if "normalized space" not in str(w.message)]
    assert unexpected == []


@pytest.mark.parametrize("normalised_actions", [False, True])
def test_scene_seeds_and_the_expert_reach_success(normalised_actions):
    env = ClapGymEnv("open_drawer+0", image_size=SIZE, view_size=SIZE, normalised_actions=normalised_actions)
    observation, info = env.reset(seed=200_000)
    reference = TaskEnv("open_drawer+0", EnvConfig(cameras=CameraConfig(SIZE)))
    reference.reset(200_000)
    assert info["instruction"] == reference.instruction and info["scene_seed"] == 200_000
    np.testing.assert_array_equal(observation["rgb"][0], reference.observe().frames["front"].rgb)
    reference.close()
    assert info["plan"] == env.task_env.task.plan().to_json() and not info["success"]
    assert observation["views_rgb"].shape == (3, SIZE, SIZE, 3) and observation["views_rgb"].any()
    outcomes = []
    for keyframe in env.task_env.task.expert(env.task_env):
        action = env.from_action(keyframe.action)
        assert env.action_space.contains(action)  # in metres, or in [-1, 1] over the scene cube
        np.testing.assert_allclose(env.to_action(action).position, keyframe.action.position, atol=1e-6)
        observation, reward, terminated, truncated, info = env.step(action)
        outcomes.append((reward, terminated, truncated, info["motion"]["ok"]))
        if terminated:
            break
    assert outcomes[-1] == (1.0, True, False, True) and info["success"]
    assert all(o == (0.0, False, False, True) for o in outcomes[:-1])
    env.close()


def test_truncated_at_the_step_limit_and_motion_failures_end_the_episode():
    env = ClapGymEnv("push_button+0", image_size=SIZE, max_steps=1)
    observation, _ = env.reset(seed=0)
    # staying where it is: a motion that succeeds, the task does not
    stay = {"position": observation["gripper_pose"][:3], "quaternion": observation["gripper_pose"][3:],
            "gripper_open": 1, "ignore_collisions": 0}
    _, reward, terminated, truncated, info = env.step(stay)
    assert (reward, terminated, truncated, info["motion"]["ok"], info["steps"]) == (0.0, False, True, True, 1)
    env.reset(seed=0)
    # far below the table (inside the scene cube's corner): no plan reaches it
    unreachable = dict(stay, position=np.array([0.7, 0.5, 0.6], dtype=np.float32))
    _, reward, terminated, truncated, info = env.step(unreachable)
    assert (reward, terminated, truncated, info["motion"]["ok"]) == (0.0, True, False, False)
    assert info["motion"]["reason"]
    env.close()


@pytest.mark.parametrize("field, value", [("position", [np.nan, 0.0, 1.0]), ("position", [0.0, np.inf, 1.0]),
                                          ("position", [0.1, 0.2]), ("quaternion", [0.0, 0.0, 0.0, 0.0]),
                                          ("quaternion", [np.nan, 0.0, 0.0, 1.0]), ("gripper_open", 5),
                                          ("ignore_collisions", -1)])
def test_an_action_outside_the_action_space_is_a_value_error_naming_its_field_not_a_hang(field, value):
    import time

    env = ClapGymEnv("push_button+0", image_size=SIZE)
    observation, _ = env.reset(seed=0)
    action = {"position": observation["gripper_pose"][:3], "quaternion": observation["gripper_pose"][3:],
              "gripper_open": 1, "ignore_collisions": 0}
    started = time.perf_counter()
    with pytest.raises(ValueError, match=field):
        env.step(action | {field: np.asarray(value)})
    assert time.perf_counter() - started < 1
    env.close()


def test_normalised_actions_span_the_scene_cube():
    env = ClapGymEnv("push_button+0", image_size=SIZE, normalised_actions=True)
    corners = {"gripper_open": 1, "ignore_collisions": 0, "quaternion": np.array([0, 0, 0, 1], np.float32)}
    assert env.action_space["position"].low.tolist() == [-1] * 3 and env.action_space["position"].high.tolist() == [1] * 3
    assert list(env.to_action(corners | {"position": np.full(3, -1.0)}).position) == pytest.approx(SCENE_LOW.tolist())
    assert list(env.to_action(corners | {"position": np.ones(3)}).position) == pytest.approx(SCENE_HIGH.tolist())
    env.close()


def test_the_registered_spec_carries_the_benchmarks_step_limit():
    assert gymnasium.spec("clap/open_drawer-0").max_episode_steps == 25
