"""The grounding corpus's scenes: the benchmark's colourable objects (cups, blocks, buttons, flat targets) in any
colour of the palette, named as the tasks name them, placed at random - and nothing else.

A pretrained VLM knows every colour and common object from the web; the tiny planner trained from scratch
knows only what it was shown. These scenes stand in for that pretraining: they carry no task, plan or
demonstration, so no scene of a test variation is ever shown, while every colour a test variation names
(the L2 colours included) appears on every kind of object. Not a GemBench task: it is not registered, has
no expert and never succeeds; `clap collect --library-scenes N` records its object-position scenes.
"""

from __future__ import annotations

import numpy as np

from ..errors import UsageError
from ..sim.assets import load_urdf
from ..sim.assets.cup import CupGeometry, cup_urdf
from ..sim.assets.objects import block_urdf, button_urdf, flat_target_urdf
from ..sim.transforms import quat_from_yaw
from ..sim.world import TABLE_HEIGHT
from .base import LanguagePlan, Task
from .colors import COLORS, EXTRA_COLORS, rgba
from .scene import sample_positions

LIBRARY_ID = "object_library+0"
CUP = CupGeometry()
BLOCK = 0.045
TARGET = 0.08
# kind -> (room on the table as a disc radius, how the tasks call an object of a colour)
KINDS = {
    "cup": (CUP.radius + 0.01, "{} cup"),
    "block": (BLOCK * 0.75, "{} block"),
    "button": (0.05, "button with the {} base"),
    "target": (TARGET * 0.72, "{} target"),
}
COLOURS = (*COLORS, *EXTRA_COLORS)
OBJECTS_PER_SCENE = (2, 5)  # inclusive range


class ObjectLibrary(Task):
    name = "object_library"
    variations = {0: None}

    def instructions(self):
        return ["point at every object on the table"]

    def plan(self):
        return LanguagePlan(())

    def build(self, env, rng):
        count = int(rng.integers(OBJECTS_PER_SCENE[0], OBJECTS_PER_SCENE[1] + 1))
        kinds = rng.choice(list(KINDS), size=count)
        colours = rng.choice(COLOURS, size=count, replace=False)  # distinct colours: every name is unique
        spots = sample_positions(rng, [KINDS[k][0] for k in kinds], margin=0.01)
        for i, (kind, colour, spot) in enumerate(zip(kinds, colours, spots)):
            quat = tuple(quat_from_yaw(rng.uniform(-np.pi, np.pi)))
            x, y, _ = spot
            if kind == "cup":
                body = load_urdf(env.world, cup_urdf(rgba(colour), CUP), (x, y, TABLE_HEIGHT), quat)
            elif kind == "block":
                body = load_urdf(env.world, block_urdf((BLOCK,) * 3, rgba(colour)), (x, y, TABLE_HEIGHT + BLOCK / 2), quat)
            elif kind == "button":
                body = load_urdf(env.world, button_urdf(rgba(colour)), (x, y, TABLE_HEIGHT), quat, fixed=True)
            else:
                body = load_urdf(env.world, flat_target_urdf((TARGET, TARGET), rgba(colour)),
                                 (x, y, TABLE_HEIGHT + 0.001), quat, fixed=True)
            env.world.add(f"{kind}{i}", body, KINDS[kind][1].format(colour))

    def success(self, env):
        return False

    def expert(self, env):
        raise UsageError("the object library's scenes have no expert: they are for object-position scenes only")
