"""What GemBench's 31 training variations show of coloured objects, and what the test levels name: the clean
protocol's reference for every corpus and text a from-scratch planner is trained on.

A pair is (template, colour): how the tasks call an object of a colour ("{} cup", "button with the {} base")
and the colour. `TRAINING_PAIRS` is what the training variations' scenes hold, targets and distractors, at
seeds 0 to SCENE_SEEDS - 1; it is written out here because reading it off the scenes costs a minute of
PyBullet, and `scene_pairs` rebuilds it from the registry (tests/tasks/test_training_objects.py asserts the
two are equal, so a task that changes its colours fails there). L2 asks to carry a colour seen on one object
to another: 20 of GemBench's 21 colours are in `training_colours()`, only pink is not.
"""

from __future__ import annotations

import re
from functools import cache

from .instruction_words import PALETTE
from .levels import L2, L3, L4, TRAIN

SCENE_SEEDS = 40
TEST_LEVELS = {"l2": L2, "l3": L3, "l4": L4}
_COLOUR = re.compile(r"\b(" + "|".join(sorted(PALETTE, key=len, reverse=True)) + r")\b")

# scene_pairs(TRAIN) at seeds 0..39, template -> colours
TRAINING_PAIRS: dict[str, tuple[str, ...]] = {
    "bulb in the {} holder": (
        "azure", "black", "blue", "cyan", "gray", "green", "magenta", "olive", "orange", "purple", "red",
        "rose", "silver", "teal", "violet", "white", "yellow"
    ),
    "button with the {} base": ("maroon", "navy", "yellow"),
    "{} block": (
        "azure", "black", "blue", "cyan", "gray", "green", "lime", "magenta", "maroon", "navy", "olive",
        "orange", "purple", "red", "rose", "silver", "teal", "violet", "white", "yellow"
    ),
    "{} bulb holder": (
        "azure", "black", "blue", "cyan", "gray", "green", "magenta", "olive", "orange", "purple", "red",
        "rose", "silver", "teal", "violet", "white", "yellow"
    ),
    "{} cup": (
        "azure", "black", "blue", "cyan", "green", "lime", "magenta", "maroon", "navy", "orange", "red",
        "rose", "silver", "teal", "violet", "white", "yellow"
    ),
    "{} jar": (
        "azure", "black", "cyan", "gray", "lime", "magenta", "maroon", "olive", "orange", "purple", "red",
        "rose", "silver", "teal", "violet", "white", "yellow"
    ),
    "{} target": (
        "azure", "black", "blue", "gray", "green", "lime", "magenta", "maroon", "olive", "orange", "purple",
        "red", "rose", "silver", "teal", "violet", "white", "yellow"
    ),
}


def pairs_of(texts) -> set[tuple[str, str]]:
    """The (template, colour) pairs of object names: each colour word becomes the template's "{}"."""
    pairs = set()
    for text in texts:
        for match in _COLOUR.finditer(text):
            pairs.add((text[:match.start()] + "{}" + text[match.end():], match.group()))
    return pairs


def scene_pairs(variations, seeds=range(SCENE_SEEDS)) -> set[tuple[str, str]]:
    """The pairs of every object the variations' scenes hold at `seeds`, as built (no expert check)."""
    from .env import TaskEnv

    pairs = set()
    for variation in variations:
        env = TaskEnv(variation)
        try:
            for seed in seeds:
                env.build_scene(seed)
                pairs |= pairs_of(env.world.descriptions.values())
        finally:
            env.close()
    return pairs


def training_pairs() -> set[tuple[str, str]]:
    return {(template, colour) for template, colours in TRAINING_PAIRS.items() for colour in colours}


def training_colours() -> frozenset[str]:
    """Every colour some training variation's scene shows, on any object."""
    return frozenset(colour for colours in TRAINING_PAIRS.values() for colour in colours)


@cache
def named_pairs(level: str) -> frozenset[tuple[str, str]]:
    """The pairs a level's variations name in their instructions and plans, for the templates the training
    scenes know ("the olive cup" -> ("{} cup", "olive"))."""
    texts = variation_texts({"train": TRAIN, **TEST_LEVELS}[level])
    found = set()
    for template in TRAINING_PAIRS:
        pattern = re.compile(re.escape(template).replace(r"\{\}", _COLOUR.pattern))
        found |= {(template, m.group(1)) for text in texts for m in pattern.finditer(text)}
    return frozenset(found)


def held_out_pairs() -> frozenset[tuple[str, str]]:
    """What the test levels name that no training scene shows: the pairings L2 holds out ("olive cup")."""
    named = frozenset().union(*(named_pairs(level) for level in TEST_LEVELS))
    return named - training_pairs()


def variation_texts(variations) -> list[str]:
    """The instructions and plan steps of `variations`."""
    from .registry import make_task

    return [text for variation in variations
            for task in (make_task(variation),) for text in (*task.instructions(), *task.plan().steps)]


def training_texts() -> list[str]:
    """The instructions and plan steps of the 31 training variations."""
    return variation_texts(TRAIN)


def as_table(pairs) -> dict[str, list[str]]:
    """Pairs as template -> sorted colours, the way run folders record them."""
    table: dict[str, list[str]] = {}
    for template, colour in sorted(pairs):
        table.setdefault(template, []).append(colour)
    return table
