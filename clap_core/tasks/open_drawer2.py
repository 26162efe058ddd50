"""open_drawer2 (L3): open the bottom drawer of a chest unlike the training one: low, wide and white,
with blue drawers graded in height and long level bar handles, which the fingers close on up and down."""

from __future__ import annotations

from ..sim.assets.cabinet import WIDE_CHEST
from .open_drawer import OpenDrawer
from .registry import register


@register
class OpenDrawer2(OpenDrawer):
    name = "open_drawer2"
    variations = {0: "bottom"}
    cabinet_spec = WIDE_CHEST
    cabinet_x = (0.60, 0.66)  # its front where the training chest's stands
    cabinet_y = (-0.08, 0.08)  # 12 cm wider
