"""close_laptop_lid: push the open laptop lid down shut.

Differs from RLBench: its laptop tasks keep the default base_rotation_bounds (any yaw) and only the
placements its waypoints reach; here the yaw is +-45 degrees, where the hand still reaches behind the lid
from the robot's side, and placements are likewise kept only where the expert has motion plans."""

from __future__ import annotations

import numpy as np

from ..sim.assets.appliances import LAPTOP, laptop
from .base import LanguagePlan
from .hinged_panels import CloseLidTask
from .registry import register


@register
class CloseLaptopLid(CloseLidTask):
    name = "close_laptop_lid"
    variations = {0: laptop(LAPTOP)}
    x_range = (0.05, 0.15)  # near the robot: the hand works behind the lid, at the far edge of its reach
    max_yaw = np.radians(45.0)
    initial_angle = (np.radians(100.0), np.radians(120.0))
    push_from_hinge = 0.9  # just below the top edge of the open lid

    def instructions(self):
        return ["close the laptop lid", "shut the laptop", "push the laptop screen down closed",
                "fold the laptop lid down", "close the laptop"]

    def plan(self):
        return LanguagePlan((("move behind the laptop lid", "push the laptop lid down"),))
