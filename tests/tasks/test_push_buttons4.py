"""push_buttons4: the order of the presses is read from the physics, and a wrong order fails."""

from clap_core.sim.action import Action
from clap_core.tasks.env import TaskEnv
from clap_core.tasks.push_button import cap_top, press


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
