"""close_fridge2 (L3): push shut the open door of a fridge unlike the training one: larger, red, hinged
on the right, with a level bar handle near the top."""

from __future__ import annotations

from ..sim.assets.appliances import FRIDGE2, hinged_box
from .close_fridge import CloseFridge
from .registry import register


@register
class CloseFridge2(CloseFridge):
    name = "close_fridge2"
    variations = {0: hinged_box(FRIDGE2)}
    # a little to the hinge's side (right: -y), so that the open door swings clear of the robot
    y_range = (-0.12, 0.04)
