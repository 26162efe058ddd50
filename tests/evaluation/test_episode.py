from clap_core.evaluation.episode import run_episode
from clap_core.policy.base import Policy
from clap_core.sim.action import Action
from clap_core.tasks.env import TaskEnv


class HoldStill(Policy):
    """Reads every observation it is given and asks to stay where the gripper is."""

    def __init__(self):
        self.observations = 0

    def act(self, observation, instruction, history):
        assert observation.frames  # rendered: the policy reads the cameras
        self.observations += 1
        return Action(observation.gripper_position, observation.gripper_quaternion, observation.gripper_open), "wait"


def test_an_episode_renders_an_observation_per_decision_and_none_it_ends_on(small_env_config, monkeypatch):
    env, policy = TaskEnv("push_button+0", small_env_config), HoldStill()
    rendered = []
    observe = env.observe
    monkeypatch.setattr(env, "observe", lambda render=True: rendered.append(render) or observe(render))
    result = run_episode(env, policy, seed=0, max_steps=3)
    assert result.steps == 3 and result.reason.startswith("step_limit")
    assert rendered == [True] * 3 and policy.observations == 3
    env.close()
