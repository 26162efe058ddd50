"""put_items_in_drawer: opening the drawer alone is not success."""

from clap_core.tasks.env import TaskEnv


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
