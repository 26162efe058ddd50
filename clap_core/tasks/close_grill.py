"""close_grill (L3, a new category): push the barbecue grill's open hood down shut."""

from __future__ import annotations

import numpy as np

from ..sim.assets.toilet_grill import GRILL, grill
from .base import LanguagePlan
from .hinged_panels import CloseLidTask
from .registry import register


@register
class CloseGrill(CloseLidTask):
    name = "close_grill"
    variations = {0: grill(GRILL)}
    x_range = (0.10, 0.20)  # near the robot, as the laptop: the hand works behind the open hood
    max_yaw = np.radians(90.0)  # RLBench's close_grill: +-pi/2
    initial_angle = (np.radians(70.0), np.radians(95.0))
    push_from_hinge = 0.75  # the hand stays clear of the handle on the hood's front
    finger_tilt = 0.0  # the hood starts at most 5 degrees past upright, so fingers pointing down clear its edge

    @property
    def part(self):
        return "grill hood"

    def instructions(self):
        return ["close the grill", "shut the barbecue", "lower the grill hood",
                "push the lid of the grill down", "close the lid of the barbecue"]

    def plan(self):
        return LanguagePlan((("move behind the grill hood", "push the grill hood down"),))
