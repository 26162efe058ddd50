"""close_fridge: push the open fridge door shut."""

from __future__ import annotations

import numpy as np

from ..sim.assets.appliances import FRIDGE, hinged_box
from .base import LanguagePlan
from .hinged_panels import CloseApplianceDoor
from .registry import register


@register
class CloseFridge(CloseApplianceDoor):
    name = "close_fridge"
    variations = {0: hinged_box(FRIDGE)}
    # at the back of the table and a little to the hinge's side, so the open door swings clear of the robot
    x_range = (0.46, 0.54)
    y_range = (-0.04, 0.12)
    max_yaw = np.radians(45.0)  # RLBench's close_fridge: +-pi/4

    def instructions(self):
        return ["close the fridge", "shut the fridge door", "push the fridge door closed",
                "close the door of the fridge", "swing the fridge door shut"]

    def plan(self):
        return LanguagePlan((("move to the outside of the fridge door", "push the fridge door closed"),))
