"""light_bulb_in: take the bulb out of the holder of the named colour and screw it into the lamp.

As RLBench's: the colour is on the bulb's holder (its stand), the bulbs themselves are alike."""

from __future__ import annotations

from ..sim.assets import load_urdf
from ..sim.assets.bulb import LAMP_HOLDER, STAND, BulbGeometry, bulb_urdf, socket_urdf
from .base import LanguagePlan, Task
from .close_jar import TWIST_GRASP, point_of, seat_and_twist, seated
from .colors import palette, rgba
from .registry import register
from .scene import sample_positions
from .skills import pick

UNSEEN = ("maroon", "lime")  # L2 colours of this task: never distractors
BULB = BulbGeometry()
BULB_RGBA = (0.95, 0.95, 0.85, 1.0)  # frosted glass, every bulb
LAMP_RGBA = (0.85, 0.82, 0.7, 1.0)


@register
class LightBulbIn(Task):
    name = "light_bulb_in"
    # training variations first, then the L2 ones (UNSEEN): a bare task name means a training one
    variations = {17: "rose", 19: "white", 1: "maroon", 2: "lime"}

    def instructions(self):
        c = self.param
        # GemBench's four, then a paraphrase of this project's
        return [f"screw in the {c} light bulb", f"screw the light bulb from the {c} holder into the lamp",
                f"pick up the light bulb from the {c} stand, lift it up to just above the lamp, then screw it down "
                "into the lamp in a clockwise fashion",
                f"put the light bulb from the {c} casing into the lamp",
                f"take the bulb out of the {c} holder and screw it into the lamp"]

    def plan(self):
        c = self.param
        return LanguagePlan(((
            f"move above the bulb in the {c} holder", f"grasp the bulb in the {c} holder",
            f"lift the bulb out of the {c} holder", "move the bulb above the lamp", "insert the bulb into the lamp",
            "screw the bulb in", "release the bulb",
        ),))

    def build(self, env, rng):
        world = env.world
        distractor = rng.choice(palette({self.param, *UNSEEN}))
        radii = [STAND.pedestal_radius, STAND.pedestal_radius, LAMP_HOLDER.pedestal_radius]
        bulb_spot, distractor_spot, lamp_spot = sample_positions(rng, radii, margin=0.05)
        for suffix, colour, spot in (("", self.param, bulb_spot), ("_distractor", distractor, distractor_spot)):
            stand = world.add(f"stand{suffix}", load_urdf(world, socket_urdf(STAND, rgba(colour)),
                                                          tuple(spot + [0, 0, STAND.height / 2]), fixed=True),
                              f"{colour} bulb holder")
            floor = point_of(world, stand, STAND.floor())
            world.add(f"bulb{suffix}", load_urdf(world, bulb_urdf(BULB_RGBA, BULB),
                                                 tuple(floor + [0, 0, BULB.height / 2])), f"bulb in the {colour} holder")
        world.add("lamp", load_urdf(world, socket_urdf(LAMP_HOLDER, LAMP_RGBA),
                                    tuple(lamp_spot + [0, 0, LAMP_HOLDER.height / 2]), fixed=True))

    def success(self, env):
        world = env.world
        return seated(world, "bulb", BULB.base_bottom(), point_of(world, "lamp", LAMP_HOLDER.floor()),
                      env.robot.attachment is not None)

    def expert(self, env):
        world, c = env.world, self.param
        glass = point_of(world, "bulb", BULB.glass_centre())
        socket = point_of(world, "lamp", LAMP_HOLDER.floor())
        objects = {f"bulb in the {c} holder": glass, "lamp": socket}
        reach, grasp, lift, *insert = self.plan().steps
        yield from pick(glass, TWIST_GRASP, (reach, grasp, lift), objects, approach=0.08)
        yield from seat_and_twist(env, "bulb", BULB.base_bottom(), socket, tuple(insert), objects)
