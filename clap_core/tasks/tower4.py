"""tower4: stack blocks of the named colours on the target square, bottom to top in the named order.

As GemBench's: +1 orange, gray, lime, rose and +3 white, teal, blue, bottom to top, on the green marker; the
table holds the target blocks only. Long-horizon: one sub-task per block, each the pick-and-place of
stack_blocks.
"""

from __future__ import annotations

from .base import LanguagePlan, Task
from .registry import register
from .scene import sample_positions
from .stack_blocks import (BLOCK_ROOM, TARGET_COLOUR, TARGET_ROOM, add_blocks, add_target, stack_block,
                           stack_levels, stacking_steps)


@register
class Tower4(Task):
    name = "tower4"
    # bottom to top; never the target square's colour
    variations = {1: ("orange", "gray", "lime", "rose"), 3: ("white", "teal", "blue")}

    def instructions(self):
        order = self.param
        stacked = ", then ".join(f"stack the {c} block on top of the {below} one" for below, c in zip(order, order[1:]))
        on_top = ", then ".join(f"the {c} block" for c in order[1:])
        # GemBench's first and last (reworded as one sentence), then paraphrases of this project's
        return [f"first place the {order[0]} block, then {stacked}",
                f"place the {', '.join(order)} cubes on top of each other",
                f"pick the {order[0]} cube and put it on the {TARGET_COLOUR} marker, then {stacked}",
                f"build a tower on the target: the {order[0]} block at the bottom, then {on_top}",
                f"stack the blocks on the target from the bottom up: {', '.join(order)}"]

    def _steps(self, level: int) -> tuple[str, ...]:
        support = "the target" if level == 0 else f"the {self.param[level - 1]} block"
        return stacking_steps(f"the {self.param[level]} block", support)

    def plan(self):
        return LanguagePlan(tuple(self._steps(level) for level in range(len(self.param))))

    def build(self, env, rng):
        target_xy, *spots = sample_positions(rng, [TARGET_ROOM] + [BLOCK_ROOM] * len(self.param))
        add_target(env.world, target_xy, rng)
        self.blocks = [f"{c}_block" for c in self.param]
        add_blocks(env.world, self.blocks, self.param, spots, rng)

    def success(self, env):
        """The named blocks, let go, stand on the target square at the levels of their place in the order."""
        return list(stack_levels(env, self.blocks)) == list(range(len(self.blocks)))

    def expert(self, env):
        world = env.world
        target, _ = world.pose("target")
        support = "target"
        for level, (block, colour) in enumerate(zip(self.blocks, self.param)):
            objects = {f"{colour} block": world.pose(block)[0], "target": target, "support": world.pose(support)[0]}
            yield from stack_block(env, block, support, self._steps(level), objects, subtask=level)
            support = block
