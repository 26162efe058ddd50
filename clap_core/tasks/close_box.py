"""close_box: the training box stands with its lid thrown back (145 to 150 degrees, against its stop, as
RLBench's, whose success needs the lid turned 2.6 rad from there); take the lid by its tab, carry it over
upright and down shut along its arc, and let go. Success is the lid within 0.1 rad of shut."""

from __future__ import annotations

import numpy as np

from .base import LanguagePlan
from .open_box import LiddedBoxTask, OpenBox
from .registry import register

CLOSED_TOLERANCE = 0.1  # rad: the lid this near its closed angle (0) counts as shut
# as RLBench's close_box, whose lid starts thrown back 2.6 rad or more: on or near its stop, held by joint friction
INITIAL_ANGLE = (np.radians(145.0), np.radians(150.0))


@register
class CloseBox(LiddedBoxTask):
    """L3 other action on a trained part: the lid is carried down rather than dropped, so that it lands
    shut on the walls instead of bouncing."""

    name = "close_box"
    variations = dict(OpenBox.variations)
    initial_angle = INITIAL_ANGLE
    # nearer the robot than open_box's: the tab of the thrown-back lid is 22 cm behind the box, 13 cm above it
    placement = ((0.08, -0.20), (0.24, 0.20))

    def instructions(self):
        return ["close the box", "shut the lid of the box", "close the box's lid",
                "grasp the lid of the box and lower it shut"]

    def plan(self):
        return LanguagePlan((("move beside the box lid", "grasp the edge of the lid", "lower the lid shut",
                              "let go of the lid"),))

    def success(self, env):
        return self.box.angle(env.world) < CLOSED_TOLERANCE

    def expert(self, env):
        reach, grasp, lower, release = self.plan().steps
        side = self.tab_side(env)
        yield from self.take_tab(env, side, (reach, grasp))
        yield from self.swing_lid(env, side, 0.0, lower)
        yield from self.let_go_of_tab(env, side, release)
