"""light_bulb_in: take the bulb of the named colour out of its stand and screw it into the lamp holder."""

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
STAND_RGBA = (0.15, 0.15, 0.15, 1.0)
LAMP_RGBA = (0.85, 0.82, 0.7, 1.0)


@register
class LightBulbIn(Task):
    name = "light_bulb_in"
    # training variations first, then the L2 ones (UNSEEN): a bare task name means a training one
    variations = {17: "rose", 19: "white", 1: "maroon", 2: "lime"}

    def instructions(self):
        c = self.param
        return [f"screw in the {c} light bulb", f"put the {c} bulb in the lamp holder",
                f"insert the {c} light bulb into the lamp and screw it in",
                f"pick up the {c} bulb and screw it into the holder"]

    def plan(self):
        c = self.param
        return LanguagePlan(((
            f"move above the {c} bulb", f"grasp the {c} bulb", f"lift the {c} bulb out of its stand",
            f"move the {c} bulb above the lamp holder", f"insert the {c} bulb into the lamp holder",
            f"screw the {c} bulb in", f"release the {c} bulb",
        ),))

    def build(self, env, rng):
        world = env.world
        distractor = rng.choice(palette({self.param, *UNSEEN}))
        radii = [STAND.pedestal_radius, STAND.pedestal_radius, LAMP_HOLDER.pedestal_radius]
        bulb_spot, distractor_spot, lamp_spot = sample_positions(rng, radii, margin=0.05)
        for suffix, colour, spot in (("", self.param, bulb_spot), ("_distractor", distractor, distractor_spot)):
            stand = world.add(f"stand{suffix}", load_urdf(world, socket_urdf(STAND, STAND_RGBA),
                                                          tuple(spot + [0, 0, STAND.height / 2]), fixed=True),
                              f"stand of the {colour} bulb")
            floor = point_of(world, stand, STAND.floor())
            world.add(f"bulb{suffix}", load_urdf(world, bulb_urdf(rgba(colour), BULB),
                                                 tuple(floor + [0, 0, BULB.height / 2])), f"{colour} bulb")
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
        objects = {f"{c} bulb": glass, "lamp holder": socket}
        reach, grasp, lift, *insert = self.plan().steps
        yield from pick(glass, TWIST_GRASP, (reach, grasp, lift), objects, approach=0.08)
        yield from seat_and_twist(env, "bulb", BULB.base_bottom(), socket, tuple(insert), objects)
