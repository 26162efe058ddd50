"""What L2 tests must be new: a task's L2 colours and shapes never appear in its training scenes, not
even as distractors."""

import numpy as np
import pybullet as pb
import pytest

from clap_core.tasks.colors import COLORS, EXTRA_COLORS, rgba
from clap_core.tasks.env import TaskEnv
from clap_core.tasks.levels import L2, TRAIN
from clap_core.tasks.registry import make_task

SCENES = range(10)


def l2_colours(task: str) -> list[str]:
    params = [make_task(v).param for v in L2 if v.partition("+")[0] == task]
    return [p for p in params if isinstance(p, str) and (p in COLORS or p in EXTRA_COLORS)]


COLOUR_TASKS = sorted({v.partition("+")[0] for v in L2 if l2_colours(v.partition("+")[0])})


def scene_colours(env) -> np.ndarray:
    """RGB of every visual shape of the task's bodies (not the robot, the table or the textured floor)."""
    c = env.world.client
    return np.array([shape[7][:3] for body in env.world.scene_objects().values()
                     for shape in pb.getVisualShapeData(body, physicsClientId=c)])


def test_colour_tasks_are_found():
    assert {"push_button", "pick_and_lift", "pick_up_cup", "stack_blocks", "slide_block_to_color_target",
            "reach_and_drag", "close_jar", "light_bulb_in"} <= set(COLOUR_TASKS)


@pytest.mark.parametrize("task", COLOUR_TASKS)
def test_training_scenes_never_show_l2_colours(task, small_env_config):
    unseen = np.array([rgba(c)[:3] for c in l2_colours(task)])
    for variation in (v for v in TRAIN if v.partition("+")[0] == task):
        env = TaskEnv(variation, small_env_config)
        for seed in SCENES:
            env.reset(seed)
            shown = np.abs(scene_colours(env)[:, None] - unseen[None]).max(axis=2) < 1e-3
            assert not shown.any(), f"{variation} seed {seed} shows an L2 colour"
        env.close()
