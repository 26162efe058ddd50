"""tower4: stack blocks of the named colours on the target square, bottom to top in the named order.

Long-horizon: one sub-task per block, each the pick-and-place of stack_blocks; a distractor block or two
of other colours stand around.
"""

from __future__ import annotations

from .base import LanguagePlan, Task
from .colors import in_words, palette
from .registry import register
from .scene import sample_positions
from .stack_blocks import (BLOCK_ROOM, TARGET_COLOUR, TARGET_ROOM, add_blocks, add_target, stack_block,
                           stack_levels, stacking_steps)


@register
class Tower4(Task):
    name = "tower4"
    # bottom to top; never the target square's colour
    variations = {1: ("red", "blue", "yellow", "cyan"), 3: ("yellow", "red", "blue")}

    def instructions(self):
        order = self.param
        on_top = ", then ".join(f"the {c} block" for c in order[1:])
        return [f"stack the {in_words(order)} blocks on the target in that order",
                f"build a tower on the target: the {order[0]} block at the bottom, then {on_top}",
                f"put the {order[0]} block on the {TARGET_COLOUR} square and stack {on_top} on it",
                f"stack the blocks on the target from the bottom up: {', '.join(order)}"]

    def _steps(self, level: int) -> tuple[str, ...]:
        support = "the target" if level == 0 else f"the {self.param[level - 1]} block"
        return stacking_steps(f"the {self.param[level]} block", support)

    def plan(self):
        return LanguagePlan(tuple(self._steps(level) for level in range(len(self.param))))

    def build(self, env, rng):
        n_distractors = int(rng.integers(1, 3))
        distractors = rng.choice(palette({*self.param, TARGET_COLOUR}), size=n_distractors, replace=False)
        target_xy, *spots = sample_positions(rng, [TARGET_ROOM] + [BLOCK_ROOM] * (len(self.param) + n_distractors))
        add_target(env.world, target_xy, rng)
        self.blocks = [f"{c}_block" for c in self.param]
        names = self.blocks + [f"distractor{i}" for i in range(n_distractors)]
        add_blocks(env.world, names, [*self.param, *distractors], spots, rng)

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
