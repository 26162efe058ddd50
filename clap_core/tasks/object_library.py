"""The grounding corpus's scenes: the benchmark's colourable objects (cups, blocks, buttons, flat targets),
named as the tasks name them, placed at random - and nothing else.

A pretrained VLM knows every colour and common object from the web; the tiny planner trained from scratch
knows only what it was shown. These scenes stand in for that pretraining under the clean protocol: an object
of a kind comes only in a colour some training variation's scene shows it in (`CORPUS`, from
training_objects.TRAINING_PAIRS), so the pairings L2 holds out ("olive cup") never appear, while the colours
they carry over from other objects do. Not a GemBench task: it is not registered, has no expert and never
succeeds; `clap collect --library-scenes N` records its object-position scenes.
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
from .colors import rgba
from .scene import sample_positions
from .training_objects import TRAINING_PAIRS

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
# kind -> the colours the training variations' scenes show it in: the only pairs the corpus holds
CORPUS = {kind: TRAINING_PAIRS[template] for kind, (_, template) in KINDS.items()}
OBJECTS_PER_SCENE = (2, 5)  # inclusive range


def corpus_names() -> list[str]:
    """Every name the corpus's scenes can give an object."""
    return [KINDS[kind][1].format(colour) for kind, colours in CORPUS.items() for colour in colours]


class ObjectLibrary(Task):
    name = "object_library"
    variations = {0: None}

    def instructions(self):
        return ["point at every object on the table"]

    def plan(self):
        return LanguagePlan(())

    def build(self, env, rng):
        count = int(rng.integers(OBJECTS_PER_SCENE[0], OBJECTS_PER_SCENE[1] + 1))
        kinds, colours = [], []
        for _ in range(count):  # every name unique: a kind's colour not drawn before, a new colour where it can
            left = {k: [c for c in CORPUS[k] if (k, c) not in zip(kinds, colours)] for k in KINDS}
            kind = str(rng.choice([k for k in KINDS if left[k]]))
            fresh = [c for c in left[kind] if c not in colours]
            options = fresh or left[kind]  # buttons come in three colours only
            kinds.append(kind)
            colours.append(options[int(rng.integers(len(options)))])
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
