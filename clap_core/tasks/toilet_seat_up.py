"""toilet_seat_up (L3, a new category): lift the toilet's lid from lying on the bowl to upright."""

from __future__ import annotations

import numpy as np

from ..sim.assets.toilet_grill import TOILET, toilet
from .base import LanguagePlan
from .hinged_panels import LiftLidTask
from .registry import register


@register
class ToiletSeatUp(LiftLidTask):
    name = "toilet_seat_up"
    variations = {0: toilet(TOILET)}
    x_range = (0.25, 0.33)
    max_yaw = np.radians(45.0)  # RLBench's toilet_seat_up: +-pi/4
    open_angle = 1.40  # RLBench's toilet_seat_up threshold (80 degrees)
    target_angle = np.radians(95.0)  # past upright: the lid then falls back against the cistern

    @property
    def part(self):
        return "toilet seat"

    def instructions(self):
        return ["lift the toilet seat up", "put the toilet seat up", "raise the toilet lid",
                "lift the lid of the toilet to upright", "flip the toilet seat up"]

    def plan(self):
        return LanguagePlan((("move the fingertips under the tab of the toilet seat", "lift the toilet seat up"),))
