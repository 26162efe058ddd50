"""close_microwave2 (L3): push shut the open door of a microwave unlike the training one: larger, white,
with a block handle and a six-button panel."""

from __future__ import annotations

from ..sim.assets.appliances import MICROWAVE2, hinged_box
from .close_microwave import CloseMicrowave
from .registry import register


@register
class CloseMicrowave2(CloseMicrowave):
    name = "close_microwave2"
    variations = {0: hinged_box(MICROWAVE2)}
