"""open_drawer3 (L3): open the bottom drawer of a chest unlike the training one: a narrow, deep green
nightstand on a tall plinth, with shallow drawers and round knobs."""

from __future__ import annotations

from ..sim.assets.cabinet import NIGHTSTAND
from .open_drawer import OpenDrawer
from .registry import register


@register
class OpenDrawer3(OpenDrawer):
    name = "open_drawer3"
    variations = {0: "bottom"}
    cabinet_spec = NIGHTSTAND
    cabinet_x = (0.64, 0.70)  # its front where the training chest's stands
