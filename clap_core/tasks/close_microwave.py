"""close_microwave: push the open microwave door shut."""

from __future__ import annotations

import numpy as np

from ..sim.assets.appliances import MICROWAVE, hinged_box
from .base import LanguagePlan
from .hinged_panels import CloseApplianceDoor
from .registry import register


@register
class CloseMicrowave(CloseApplianceDoor):
    name = "close_microwave"
    variations = {0: hinged_box(MICROWAVE)}
    x_range = (0.42, 0.50)
    max_yaw = np.radians(22.5)  # RLBench's close_microwave: +-pi/8

    def instructions(self):
        return ["close the microwave", "shut the microwave door", "push the microwave door closed",
                "close the door of the microwave", "swing the microwave door shut"]

    def plan(self):
        return LanguagePlan((("move to the outside of the microwave door", "push the microwave door closed"),))
