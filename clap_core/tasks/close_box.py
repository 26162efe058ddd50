"""close_box: the training box stands with its lid open; take the lid by its tab, lower it shut along its
arc and let go."""

from __future__ import annotations

import numpy as np

from .base import LanguagePlan
from .hinge_motion import load_opened
from .open_box import LiddedBoxTask, OpenBox
from .registry import register

CLOSED_TOLERANCE = 0.1  # rad: the lid this near its closed angle (0) counts as shut
INITIAL_ANGLE = (np.radians(80.0), np.radians(100.0))  # joint friction holds the lid up on either side of upright


@register
class CloseBox(LiddedBoxTask):
    """L3 other action on a trained part: the lid is carried down rather than dropped, so that it lands
    shut on the walls instead of bouncing."""

    name = "close_box"
    variations = dict(OpenBox.variations)

    def instructions(self):
        return ["close the box", "shut the lid of the box", "close the box's lid",
                "grasp the lid of the box and lower it shut"]

    def plan(self):
        return LanguagePlan((("move beside the box lid", "grasp the edge of the lid", "lower the lid shut",
                              "let go of the lid"),))

    def build(self, env, rng):
        def load():
            self.box = self.load_placed_box(env, rng)
            return self.box.body, self.box.lid

        env.world.add("box", load_opened(env, rng, load, INITIAL_ANGLE))

    def success(self, env):
        return self.box.angle(env.world) < CLOSED_TOLERANCE

    def expert(self, env):
        reach, grasp, lower, release = self.plan().steps
        side = self.tab_side(env)
        yield from self.take_tab(env, side, (reach, grasp))
        yield from self.swing_lid(env, side, 0.0, lower)
        yield from self.let_go_of_tab(env, side, release)
