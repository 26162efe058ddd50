"""open_microwave (L3, the other action on a trained part): pull the training microwave's shut door open by
its handle."""

from __future__ import annotations

import numpy as np

from ..sim.assets.appliances import MICROWAVE, hinged_box
from .base import LanguagePlan
from .close_microwave import CloseMicrowave
from .hinged_panels import OpenPartTask
from .registry import register


@register
class OpenMicrowave(OpenPartTask):
    name = "open_microwave"
    variations = {0: hinged_box(MICROWAVE)}
    # where the microwave stands in training
    x_range, y_range, max_yaw = CloseMicrowave.x_range, CloseMicrowave.y_range, CloseMicrowave.max_yaw
    open_angle = np.radians(80.0)  # RLBench's open_microwave threshold
    grip_tilt = np.radians(85.0)
    target_angle = np.radians(90.0)

    def instructions(self):
        return ["open the microwave", "pull the microwave door open",
                "grip the microwave handle and swing the door open", "open the door of the microwave",
                "take the microwave handle and pull the door towards you"]

    def plan(self):
        return LanguagePlan((("move in front of the microwave handle", "grasp the microwave handle",
                              "pull the microwave door open"),))
