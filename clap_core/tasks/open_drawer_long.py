"""open_drawer_long (L3): open the named drawer of a taller chest with four drawers."""

from __future__ import annotations

from ..sim.assets.cabinet import TALL_CHEST, drawer_names
from .open_drawer import OpenDrawer
from .registry import register


@register
class OpenDrawerLong(OpenDrawer):
    name = "open_drawer_long"
    variations = dict(enumerate(drawer_names(4)))
    cabinet_spec = TALL_CHEST

    def instructions(self):
        d = self.param
        return [f"open the {d} drawer", f"pull the {d} drawer of the four out",
                f"grip the {d} handle and pull the {d} drawer open", f"slide the {d} drawer open",
                f"open the {d} drawer of the tall cabinet"]
