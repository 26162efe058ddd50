"""lamp_on (L2): press the switch on the desk lamp's base to turn the lamp on.

The lamp is wired in the simulation: after every physics step the switch's joint is read, and the bulb
shows its lit colour exactly while the switch is pressed down, so that the light follows the physics
whoever or whatever pushes the switch."""

from __future__ import annotations

import numpy as np
import pybullet as pb

from ..sim.assets import link_index, load_urdf
from ..sim.assets.lamp import BULB_LIT, BULB_OFF, LampGeometry, lamp_urdf
from ..sim.assets.objects import BUTTON_TRAVEL
from ..sim.robot import BASE_POSITION
from ..sim.transforms import quat_from_yaw, top_down_quat, yaw_of
from ..sim.world import World
from .base import LanguagePlan, Task
from .registry import register
from .scene import sample_positions
from .skills import keyframe, up

BODY_RGBA = (0.16, 0.16, 0.18, 1.0)
SHADE_RGBA = (0.1, 0.38, 0.24, 1.0)
PRESSED = -0.6 * BUTTON_TRAVEL  # switch joint position below which the lamp is on
FACING = np.deg2rad(30)  # the lamp faces away from the robot, give or take this, so its switch is in front


def bulb_colour(world: World, body: int, bulb: int) -> np.ndarray:
    """The bulb's visual colour (rgba) as the renderer has it."""
    shape = next(s for s in pb.getVisualShapeData(body, physicsClientId=world.client) if s[1] == bulb)
    return np.array(shape[7])


@register
class LampOn(Task):
    name = "lamp_on"
    variations = {0: LampGeometry()}

    def instructions(self):
        return ["turn on the lamp", "switch the lamp on", "press the switch to light the lamp",
                "push the button on the lamp's base to turn it on", "light up the desk lamp"]

    def plan(self):
        return LanguagePlan((("move above the lamp's switch", "press the lamp's switch down"),))

    def build(self, env, rng):
        world = env.world
        lamp = self.param
        half_diagonal = float(np.hypot(*lamp.foot[:2])) / 2
        (spot,) = sample_positions(rng, [half_diagonal])
        away = np.arctan2(spot[1] - BASE_POSITION[1], spot[0] - BASE_POSITION[0])
        quat = quat_from_yaw(away + rng.uniform(-FACING, FACING))
        body = load_urdf(world, lamp_urdf(BODY_RGBA, SHADE_RGBA, geometry=lamp),
                         tuple(spot + [0, 0, lamp.foot[2] / 2]), tuple(quat), fixed=True)
        world.add("lamp", body, "desk lamp")
        self.switch = link_index(world, body, "switch")
        self.bulb = link_index(world, body, "bulb")
        lit = False

        def wire():
            nonlocal lit
            on = world.joint_position(body, self.switch) < PRESSED
            if on != lit:
                lit = on
                pb.changeVisualShape(body, self.bulb, rgbaColor=BULB_LIT if on else BULB_OFF,
                                     physicsClientId=world.client)

        env.on_sim_step(wire)

    def _switch_top(self, env) -> np.ndarray:
        lo, hi = env.world.aabb("lamp", self.switch)
        return np.array([(lo[0] + hi[0]) / 2, (lo[1] + hi[1]) / 2, hi[2]])

    def success(self, env):
        world = env.world
        pressed = world.joint_position("lamp", self.switch) < PRESSED
        lit = np.allclose(bulb_colour(world, world.bodies["lamp"], self.bulb), BULB_LIT, atol=1e-3)
        return pressed and lit

    def expert(self, env):
        top = self._switch_top(env)
        objects = {"lamp switch": top, "lamp bulb": env.world.pose("lamp", self.bulb)[0]}
        # fingers closed along the lamp's y axis, so that the hand is at its thinnest towards the post
        quat = top_down_quat(yaw_of(env.world.pose("lamp")[1]) + np.pi / 2)
        move, press = self.plan().steps
        yield keyframe(up(top, 0.08), quat, False, move, objects)
        yield keyframe(up(top, -BUTTON_TRAVEL), quat, False, press, objects, ignore_collisions=True)
