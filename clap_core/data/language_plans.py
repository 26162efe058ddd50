"""Language-plan samples for the planner's first round: task instruction -> ordered step instructions.

Each variation contributes its instruction paraphrases, each paired with its language plan, and
paraphrases of the plan's steps made by the project's own templates (verb and noun synonyms, where
a modifier stands). Which levels contribute is a setting (training tasks by default) and is recorded
in every sample, so that a reader knows whether a test task's plan was seen in training.

`recolour` redraws the colours a round-1 conversation names (the planner's `plan_recolour`): a pretrained
language model copies a colour it reads into the plan it writes, whatever the colour; a from-scratch one
learns which colours go with which task's plan unless it is shown otherwise. The colours drawn for a task
are colours some training variation's scene shows (training_objects.training_colours: never pink) less every
colour a test variation of that task names (`held_out_colours`), so no test variation's instruction or plan
is ever written.
"""

from __future__ import annotations

import re
from dataclasses import dataclass
from functools import cache

import numpy as np
import torch

from ..tasks.instruction_words import PALETTE
from ..tasks.registry import is_implemented, level_variations, make_task
from ..tasks.training_objects import training_colours

# Rewrites of a step's opening words: the first pattern that matches is used; each option list starts
# with the original wording. Motions without an object ("move above ...") and with one ("move the cup ...")
# take different verbs.
OPENING_RULES = [
    (r"^move (above|to|over|in front of|behind|towards|next to|beside|outside|under)\b",
     [r"move \1", r"go \1", r"bring the gripper \1"]),
    (r"^move (the|a|an)\b", [r"move \1", r"carry \1", r"bring \1"]),
    (r"^press (.+) down$", [r"press \1 down", r"push \1 down", r"press down \1"]),
    (r"^grasp\b", ["grasp", "grab", "grip", "take hold of"]),
    (r"^lift\b", ["lift", "raise"]),
    (r"^press\b", ["press", "push"]),
    (r"^pull\b", ["pull", "draw"]),
    (r"^(put|place)\b", ["put", "place", "set"]),
    (r"^push\b", ["push", "shove"]),
    (r"^release\b", ["release", "let go of"]),
    (r"^close\b", ["close", "shut"]),
    (r"^slide\b", ["slide", "push"]),
    (r"^insert\b", ["insert", "put"]),
    (r"^drag\b", ["drag", "pull"]),
    (r"^(rotate|twist)\b", ["rotate", "twist", "turn"]),
]
NOUN_SYNONYMS = {
    "block": ["block", "cube"],
    "cube": ["cube", "block"],
    "target": ["target", "goal"],
    "cupboard": ["cupboard", "cabinet"],
    "stick": ["stick", "rod"],
}
# Steps sometimes come with a word that places them in time.
TIME_WORDS = ["", "now ", "next, "]
TEST_LEVELS = ("l2", "l3", "l4")
COLOUR_WORD = re.compile(r"\b(" + "|".join(PALETTE) + r")\b")


def _pick(options: list[str], rng: np.random.Generator) -> str:
    return options[int(rng.integers(len(options)))]


def paraphrase_step(step: str, rng: np.random.Generator) -> str:
    out = step
    for pattern, options in OPENING_RULES:
        if re.search(pattern, out):
            out = re.sub(pattern, _pick(options, rng), out, count=1)
            break
    for noun, options in NOUN_SYNONYMS.items():
        if re.search(rf"\b{noun}\b", out) and rng.random() < 0.5:
            out = re.sub(rf"\b{noun}\b", _pick(options, rng), out)
    return _pick(TIME_WORDS, rng) + out


@cache
def held_out_colours(task: str) -> frozenset[str]:
    """The palette colours that any test-level variation of `task` (a task name) names in its instructions or plan."""
    colours: set[str] = set()
    for variation in (v for level in TEST_LEVELS for v in level_variations(level) if is_implemented(v)):
        test = make_task(variation)
        if test.name == task:
            texts = [*test.instructions(), *(step for sub in test.plan().to_json() for step in sub)]
            colours |= {c for text in texts for c in COLOUR_WORD.findall(text)}
    return frozenset(colours)


@cache
def recolour_choices(task: str) -> tuple[str, ...]:
    """The colours `recolour` may draw for `task` (a task name)."""
    seen = training_colours()
    return tuple(c for c in PALETTE if c in seen and c not in held_out_colours(task))


def recolour(texts: list[str], task: str, rng: np.random.Generator) -> list[str]:
    """`texts` (an instruction first, then what is written from it) with each palette colour the first one
    names replaced, the same way in all of them, by a colour drawn from `recolour_choices(task)` less every
    colour the texts already name (so two colours never merge into one). Texts whose
    instruction names no colour come back unchanged."""
    named = list(dict.fromkeys(COLOUR_WORD.findall(texts[0])))
    present = {c for text in texts for c in COLOUR_WORD.findall(text)}
    choices = [c for c in recolour_choices(task) if c not in present]
    if not named or len(choices) < len(named):
        return list(texts)
    drawn = dict(zip(named, rng.choice(choices, size=len(named), replace=False).tolist()))
    return [COLOUR_WORD.sub(lambda m: drawn.get(m.group(), m.group()), text) for text in texts]


@dataclass(frozen=True)
class LanguagePlanSample:
    variation: str
    instruction: str
    plan: list[list[str]]  # sub-tasks, each a list of step instructions
    source_levels: tuple[str, ...]
    paraphrased: bool


class LanguagePlanDataset(torch.utils.data.Dataset):
    """All (instruction paraphrase, plan) pairs of the chosen levels' variations, each once with the
    canonical plan and `plan_paraphrases` times with template-paraphrased steps. Deterministic given `seed`."""

    def __init__(self, levels: tuple[str, ...] = ("train",), plan_paraphrases: int = 2, seed: int = 0):
        self.levels = tuple(levels)
        rng = np.random.default_rng(seed)
        variations = [v for level in self.levels for v in level_variations(level) if is_implemented(v)]
        self.samples: list[LanguagePlanSample] = []
        for variation in dict.fromkeys(variations):
            task = make_task(variation)
            plan = task.plan().to_json()
            for instruction in task.instructions():
                self.samples.append(LanguagePlanSample(variation, instruction, plan, self.levels, False))
                for _ in range(plan_paraphrases):
                    new = [[paraphrase_step(step, rng) for step in sub] for sub in plan]
                    self.samples.append(LanguagePlanSample(variation, instruction, new, self.levels, True))

    def __len__(self) -> int:
        return len(self.samples)

    def __getitem__(self, i: int) -> LanguagePlanSample:
        return self.samples[i]


def collate_language_plans(batch: list[LanguagePlanSample]) -> dict[str, list]:
    return {"variation": [s.variation for s in batch], "instruction": [s.instruction for s in batch],
            "plan": [s.plan for s in batch], "source_levels": [s.source_levels for s in batch]}
