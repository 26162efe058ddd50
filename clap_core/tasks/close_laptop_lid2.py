"""close_laptop_lid2 (L3): push down the open lid of a laptop unlike the training one: larger, thinner,
black, lying on the table without a stand."""

from __future__ import annotations

from ..sim.assets.appliances import LAPTOP2, laptop
from .close_laptop_lid import CloseLaptopLid
from .registry import register


@register
class CloseLaptopLid2(CloseLaptopLid):
    name = "close_laptop_lid2"
    variations = {0: laptop(LAPTOP2)}
