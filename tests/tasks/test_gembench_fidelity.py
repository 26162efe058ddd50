"""The scenes, plans and success checks that must be GemBench's (docs/benchmark.md, the paragraph after the
levels): what each L4 scene holds and the order of its sub-goals, all nine groceries on the table, and
success only for an object held at the target or a grocery let go."""

import numpy as np
import pybullet as pb
import pytest

from clap_core.sim.action import Action
from clap_core.sim.assets.groceries import GROCERIES
from clap_core.tasks.env import TaskEnv
from clap_core.tasks.registry import make_task

# GemBench's L4 scenes: the task's objects as described in the scene (name and colour), and the objects each
# sub-goal after the first works on, in order. None: a distractor of some other colour.
L4_SCENES = {
    "push_buttons4+1": ([f"button with the {c} base" for c in ("navy", "teal")] + [None, None],
                        ["navy", "teal"]),
    "push_buttons4+2": ([f"button with the {c} base" for c in ("green", "yellow", "rose")] + [None],
                        ["green", "yellow", "rose"]),
    "push_buttons4+3": ([f"button with the {c} base" for c in ("maroon", "blue", "orange", "magenta")],
                        ["maroon", "blue", "orange", "magenta"]),
    "tower4+1": (["green target"] + [f"{c} block" for c in ("orange", "gray", "lime", "rose")],
                 ["orange", "gray", "lime", "rose"]),
    "tower4+3": (["green target"] + [f"{c} block" for c in ("white", "teal", "blue")], ["white", "teal", "blue"]),
    "put_items_in_drawer+0": (["cabinet", "blue block", "yellow cylinder", "red moon"],
                              ["bottom drawer", "block", "cylinder", "moon"]),
    "put_items_in_drawer+2": (["cabinet", "blue block", "yellow cylinder", "red moon"],
                              ["top drawer", "block", "cylinder", "moon"]),
    "put_items_in_drawer+4": (["cabinet", "blue block", "red moon", "yellow cylinder"],
                              ["middle drawer", "block", "moon", "cylinder"]),
    # GemBench's seven, one sub-task each; the expert's order is ours (tallest first)
    "put_all_groceries_in_cupboard+0": (["cupboard", "crackers box", "chocolate jello box", "strawberry jello box",
                                         "soup can", "spam can", "mustard bottle", "sugar box"],
                                        ["sugar box", "mustard bottle", "crackers box", "soup can",
                                         "chocolate jello box", "strawberry jello box", "spam can"]),
}


@pytest.mark.parametrize("variation", list(L4_SCENES))
def test_l4_scene_holds_gembench_objects_and_plan_follows_its_order(variation, small_env_config):
    expected, order = L4_SCENES[variation]
    env = TaskEnv(variation, small_env_config)
    for seed in (0, 1):
        env.reset(seed)
        shown = [env.world.descriptions[name] for name in env.world.scene_objects()]
        named = [e for e in expected if e is not None]
        assert sorted(d for d in shown if d in named) == sorted(named), f"{variation} seed {seed}: {shown}"
        assert len(shown) == len(expected), f"{variation} seed {seed}: {shown}"
    plan = env.task.plan()
    assert len(plan.subtasks) == len(order)
    for subtask, thing in zip(plan.subtasks, order):
        assert all(thing in step for step in subtask if "let go" not in step), subtask
    env.close()


def test_push_buttons4_distractors_have_other_colours(small_env_config):
    env = TaskEnv("push_buttons4+1", small_env_config)
    env.reset(0)
    bases = [d for d in env.world.descriptions.values() if d.startswith("button with the")]
    assert len(set(bases)) == 4
    env.close()


@pytest.mark.parametrize("variation", ["put_groceries_in_cupboard+0", "put_groceries_in_cupboard+7"])
def test_put_groceries_scene_holds_all_nine_groceries(variation, small_env_config):
    env = TaskEnv(variation, small_env_config)
    for seed in range(3):
        env.reset(seed)
        assert set(GROCERIES) <= set(env.world.bodies), f"{variation} seed {seed}"
    env.close()


def test_pick_and_lift_object_at_target_without_a_grasp_fails(small_env_config):
    """The block put inside the target region by hand, the gripper empty: not a success."""
    env = TaskEnv("pick_and_lift+0", small_env_config)
    env.reset(0)
    pb.resetBasePositionAndOrientation(env.world.bodies["block"], env.task.target.tolist(), (0, 0, 0, 1),
                                       physicsClientId=env.world.client)
    assert np.linalg.norm(env.world.pose("block")[0] - env.task.target) < 1e-6
    assert not env.success()
    env.close()


def test_grocery_left_in_the_hand_fails(small_env_config):
    """put_groceries_in_cupboard: the item carried into the cupboard but not let go is no success; let go, it is."""
    env = TaskEnv("put_groceries_in_cupboard+3", small_env_config)
    env.reset(0)
    task = make_task("put_groceries_in_cupboard+3")
    put = task.plan().steps[4]
    for kf in env.task.expert(env):
        if kf.step == put:
            assert env.step(Action(kf.action.position, kf.action.quaternion, False, True)).ok  # in, still closed
            break
        assert env.step(kf.action).ok
    assert env.task.cupboard.contains(0, env.world.pose("soup can")[0]) and env.holding("soup can")
    assert not env.success()
    assert env.step(kf.action).ok  # the same pose, the gripper opened
    assert env.success()
    env.close()
