"""open_laptop_lid (L3, the other action on a trained part): lift the training laptop's shut lid open.

Differs from RLBench: the yaw range of close_laptop_lid (+-45 degrees; RLBench's laptop takes any yaw its
waypoints reach), and a stricter success (see open_angle)."""

from __future__ import annotations

import numpy as np

from ..sim.assets.appliances import LAPTOP, laptop
from .base import LanguagePlan
from .hinged_panels import LiftLidTask
from .registry import register


@register
class OpenLaptopLid(LiftLidTask):
    name = "open_laptop_lid"
    variations = {0: laptop(LAPTOP)}
    # further than in training (0.05..0.15): within 0.35 m of the robot's base the wrist cannot point the
    # fingertips down under the lip this low
    x_range = (0.22, 0.32)
    # RLBench's own check is any motion at all; a screen tilted up past 1.2 rad (69 degrees) faces the user
    max_yaw = np.radians(45.0)
    open_angle = 1.2
    target_angle = np.radians(100.0)  # past upright: the lid then stays open when let go

    def instructions(self):
        return ["open the laptop lid", "open the laptop", "lift the laptop screen up",
                "raise the lid of the laptop", "flip the laptop open"]

    def plan(self):
        return LanguagePlan((("move the fingertips under the front edge of the laptop lid",
                              "lift the laptop lid open"),))
