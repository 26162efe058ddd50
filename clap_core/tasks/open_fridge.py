"""open_fridge (L3, the other action on a trained part): pull the training fridge's shut door open by its handle."""

from __future__ import annotations

import numpy as np

from ..sim.assets.appliances import FRIDGE, hinged_box
from .base import LanguagePlan
from .close_fridge import CloseFridge
from .hinged_panels import OpenPartTask
from .registry import register


@register
class OpenFridge(OpenPartTask):
    name = "open_fridge"
    variations = {0: hinged_box(FRIDGE)}
    # where the fridge stands in training
    x_range, y_range, max_yaw = CloseFridge.x_range, CloseFridge.y_range, CloseFridge.max_yaw
    open_angle = np.radians(70.0)  # RLBench's open_fridge threshold
    grip_tilt = np.radians(85.0)
    target_angle = np.radians(90.0)

    def instructions(self):
        return ["open the fridge", "pull the fridge door open", "grip the fridge handle and swing the door open",
                "open the door of the fridge", "take the fridge handle and pull the door towards you"]

    def plan(self):
        return LanguagePlan((("move in front of the fridge handle", "grasp the fridge handle",
                              "pull the fridge door open"),))
