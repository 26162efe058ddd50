"""put_cube_in_safe: pick up the cube from the table and put it on the bottom shelf of the safe.

An L2 shape: the scene, expert and success check of put_money_in_safe with a cube in place of the money.
"""

from __future__ import annotations

from ..sim.assets.objects import block_urdf
from .colors import rgba
from .put_money_in_safe import PutInSafe, SafeItem
from .registry import register

CUBE = 0.045
# Grasped through its centre across either pair of side faces; let go a little behind the opening, as
# the money is: a hand reaching deeper into the low bottom shelf leaves the Panda's reach. A training colour,
# so that only the shape is new.
CUBE_ITEM = SafeItem("cube", (CUBE,) * 3, block_urdf((CUBE,) * 3, rgba("red")), grasp_axes=(0, 1),
                     grasp_height=0.0, release_depth=0.07)


@register
class PutCubeInSafe(PutInSafe):
    name = "put_cube_in_safe"
    variations = {0: "bottom"}
    item = CUBE_ITEM

    def instructions(self):
        s = self.param
        return [f"put the cube in the safe on the {s} shelf", f"place the cube on the {s} shelf of the safe",
                f"pick up the block and put it in the safe on the {s} shelf",
                f"leave the cube on the {s} shelf of the safe", f"stash the cube away on the {s} shelf of the safe"]
