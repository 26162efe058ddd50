"""L2's new shapes and lamp: graspable parts, exact convex partitions of concave outlines that
leave the hollows open to collision, and a lamp wired to its switch."""

from dataclasses import replace

import numpy as np
import pybullet as pb
import pytest

from clap_core.sim.assets import load_urdf
from clap_core.sim.assets.lamp import BULB_LIT, BULB_OFF
from clap_core.sim.assets.shapes import (CrescentGeometry, convex_parts, cross2d, cylinder_object, moon_object,
                                         polygon_area_centroid, star_object, star_outline, duck_object)
from clap_core.sim.assets.urdf import Link, Shape, urdf_text
from clap_core.sim.world import TABLE_HEIGHT, World
from clap_core.tasks.env import TaskEnv
from clap_core.tasks.lamp_on import bulb_colour

RED = (1.0, 0.0, 0.0, 1.0)


def test_grasped_parts_fit_the_gripper():
    for make in (cylinder_object, star_object, moon_object, duck_object):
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
