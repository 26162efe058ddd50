"""L2 variations with new colours (reach_and_drag, close_jar, light_bulb_in), new shapes (pick_and_lift_*)
and lamp_on: experts, the unseen colours kept out of training scenes, the concave meshes' collision
and the lamp's wiring."""

from dataclasses import replace

import numpy as np
import pybullet as pb
import pytest

from clap_core.sim.assets import load_urdf
from clap_core.sim.assets.lamp import BULB_LIT, BULB_OFF
from clap_core.sim.assets.shapes import (CrescentGeometry, convex_parts, cross2d, cylinder_object, moon_object,
                                         polygon_area_centroid, star_object, star_outline, toy_dog_object)
from clap_core.sim.assets.urdf import Link, Shape, urdf_text
from clap_core.sim.world import TABLE_HEIGHT, World
from clap_core.tasks import close_jar, light_bulb_in, reach_and_drag
from clap_core.tasks.colors import rgba
from clap_core.tasks.env import TaskEnv
from clap_core.tasks.lamp_on import bulb_colour
from clap_core.tasks.levels import TRAIN
from clap_core.tasks.registry import task_classes

L2_VARIATIONS = (
    "reach_and_drag+5", "reach_and_drag+7", "close_jar+3", "close_jar+4", "light_bulb_in+1", "light_bulb_in+2",
    "lamp_on+0", "pick_and_lift_cylinder+0", "pick_and_lift_star+0", "pick_and_lift_moon+0", "pick_and_lift_toy+0",
)
SEEDS = range(1000, 1003)
RED = (1.0, 0.0, 0.0, 1.0)


@pytest.mark.parametrize("variation", L2_VARIATIONS)
def test_expert_solves_l2_variation(variation, small_env_config):
    env = TaskEnv(variation, small_env_config)
    for seed in SEEDS:
        env.reset(seed)
        assert not env.success(), f"{variation} seed {seed}: success before any action"
        steps = []
        for kf in env.task.expert(env):
            if not steps or steps[-1] != kf.step:
                steps.append(kf.step)
            result = env.step(kf.action)
            assert result.ok, f"{variation} seed {seed}: {kf.step!r} failed: {result.reason}"
        assert tuple(steps) == env.task.plan().steps
        assert env.success(), f"{variation} seed {seed}: the expert did not succeed"
    env.close()


@pytest.mark.parametrize("module", [reach_and_drag, close_jar, light_bulb_in], ids=lambda m: m.__name__)
def test_l2_colours_never_appear_in_training_scenes(module, small_env_config):
    name = module.__name__.rpartition(".")[2]
    task = task_classes()[name]
    assert set(module.UNSEEN) <= set(task.variations.values())
    unseen = [np.array(rgba(c)) for c in module.UNSEEN]
    for variation in (v for v in TRAIN if v.startswith(f"{name}+")):
        env = TaskEnv(variation, small_env_config)
        for seed in range(10):
            env.reset(seed)
            shown = [np.array(s[7]) for body in env.world.scene_objects().values()
                     for s in pb.getVisualShapeData(body, physicsClientId=env.world.client)]
            assert not any(np.allclose(s, u) for s in shown for u in unseen), f"{variation} seed {seed}"
        env.close()


def test_grasped_parts_fit_the_gripper():
    for make in (cylinder_object, star_object, moon_object, toy_dog_object):
        assert make(RED).grasp_width < 0.07, make.__name__


@pytest.mark.parametrize("outline", [star_outline(), CrescentGeometry().outline()], ids=["star", "moon"])
def test_concave_outline_is_partitioned_exactly_into_convex_parts(outline):
    parts = convex_parts(outline)
    assert len(parts) > 1
    area, _ = polygon_area_centroid(outline)
    assert sum(polygon_area_centroid(outline[p])[0] for p in parts) == pytest.approx(area)
    for p in parts:
        edges = np.roll(outline[p], -1, axis=0) - outline[p]
        assert np.all(cross2d(edges, np.roll(edges, -1, axis=0)) >= -1e-12)


def test_moon_hollow_is_open_to_collision():
    """A probe sphere dropped into the moon's hollow (inside its convex hull) falls to the table; one
    dropped onto the band comes to rest on top of it."""
    world = World()
    moon = moon_object(RED)
    thickness = 2 * moon.rest_height
    geometry = CrescentGeometry()
    _, centroid = polygon_area_centroid(geometry.outline())
    centre = np.array([0.2, 0.0, TABLE_HEIGHT + moon.rest_height])
    load_urdf(world, moon.urdf, tuple(centre), fixed=True)
    probe_radius = 0.005
    probe = urdf_text("probe", [Link("base", [Shape("sphere", (probe_radius,))], 0.01)])
    hollow = np.array([geometry.cut_offset - geometry.cut_radius + 0.012, 0.0]) - centroid
    band = np.array(moon.grasp_point[:2])
    for xy, rest in ((hollow, probe_radius), (band, thickness + probe_radius)):
        body = load_urdf(world, probe, (centre[0] + xy[0], centre[1] + xy[1], TABLE_HEIGHT + 0.06))
        world.step(240)
        assert world.pose(body)[0][2] - TABLE_HEIGHT == pytest.approx(rest, abs=2e-3)
        pb.removeBody(body, physicsClientId=world.client)
    world.close()


def test_lamp_lights_exactly_while_its_switch_is_pressed(small_env_config):
    env = TaskEnv("lamp_on+0", small_env_config)
    env.reset(0)
    task, world = env.task, env.world
    lamp = world.bodies["lamp"]
    assert np.allclose(bulb_colour(world, lamp, task.bulb), BULB_OFF, atol=1e-3)
    keyframes = list(task.expert(env))
    for kf in keyframes:
        assert env.step(kf.action).ok
    assert np.allclose(bulb_colour(world, lamp, task.bulb), BULB_LIT, atol=1e-3)
    # the hand lets go of the switch, which stays down, and the lamp stays on
    assert env.step(replace(keyframes[0].action, ignore_collisions=True)).ok
    assert env.success()
    # pull the switch back up: the light goes out with the next physics step
    pb.resetJointState(lamp, task.switch, 0.0, physicsClientId=world.client)
    world.step()
    assert np.allclose(bulb_colour(world, lamp, task.bulb), BULB_OFF, atol=1e-3)
    assert not env.success()
    env.close()
