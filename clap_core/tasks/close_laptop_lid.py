"""close_laptop_lid: push the open laptop lid down shut."""

from __future__ import annotations

import numpy as np

from ..sim.assets.appliances import LAPTOP, laptop
from ..sim.transforms import gripper_quat
from .base import LanguagePlan
from .hinged_panels import ClosePanelTask
from .registry import register

# The lid starts tilted back past upright; fingers pointing straight down would cross its top edge, so
# they lean towards the front by more than the lid leans back.
FINGER_TILT = np.radians(20.0)


@register
class CloseLaptopLid(ClosePanelTask):
    name = "close_laptop_lid"
    variations = {0: laptop(LAPTOP)}
    x_range = (0.05, 0.15)  # near the robot: the hand works behind the lid, at the far edge of its reach
    initial_angle = (np.radians(100.0), np.radians(120.0))
    push_from_hinge = 0.9  # just below the top edge of the open lid

    def instructions(self):
        return ["close the laptop lid", "shut the laptop", "push the laptop screen down closed",
                "fold the laptop lid down", "close the laptop"]

    def plan(self):
        return LanguagePlan((("move behind the laptop lid", "push the laptop lid down"),))

    def push_quat(self, frame):
        panel = self.appliance.panel
        front = frame.direction(0.0, panel.span)  # from the hinge towards the front, lid shut
        approach = np.cos(FINGER_TILT) * np.array([0.0, 0.0, -1.0]) + np.sin(FINGER_TILT) * front
        # fingers close along the hinge; of its two directions take the one nearer the home pose's (-y),
        # which keeps the wrist joint away from its limits
        hinge = frame.direction(0.0, panel.axis)
        return gripper_quat(approach, hinge if hinge[1] < 0 else -hinge)
