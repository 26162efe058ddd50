"""The planner's conversations and the strict parsing of its answers.

Round 1 (text only): task description (+ previous step) -> {"plan": [steps of the current sub-task]}.
Round 2 (the three views, top/front/side, as images): plan (or, in one-round mode, the task description)
(+ previous step) -> {"objects": {name: [[u,v] x 3]}, "step": "...", "keypoint": [[u,v] x 3]}: the
task-related objects first, then the step instruction, then the keypoint, each point as its pixel in
every view. Object-position samples ask for named objects and answer {"objects": ...}.
Without the previous step (the last-step ablation) round 1 gives the whole plan: nothing else tells
which sub-task is current.

Answers are compact JSON with integer pixels; parsing accepts exactly the keys asked for, and any
deviation - bad JSON, a missing or extra key, a wrong type, a pixel off the image - is a
`PlannerOutputError` carrying the raw text.
"""

from __future__ import annotations

import json
import re
from dataclasses import dataclass, field

import numpy as np
import torch

from ..errors import ClapError

N_VIEWS = 3
VIEW_NAMES = ("top", "front", "side")
# which of an answer's tokens the language model learns to write: every one, an objects answer's names only, none
TEXT_LOSSES = ("all", "names", "none")
# a JSON key whose value is a point value ([[u, v], ...]): in an objects answer, an object's name
_POINT_KEY = re.compile(r'"((?:[^"\\]|\\.)*)":\[\[')


@dataclass(frozen=True)
class PromptOptions:
    """The switches that change what a conversation holds (Table 3's reasoning ablations)."""

    last_step: bool = True  # the previous step instruction is an input
    reason_plan: bool = True  # two rounds: a text-only plan first, then the views with that plan
    reason_objects: bool = True  # round 2 names the task-related objects and their pixels first


@dataclass
class Conversation:
    """One training or validation example: a user prompt (with the views as images, or none), the answer
    the model learns, and the ground truth the validation metrics compare against."""

    kind: str  # "plan" (round 1), "step" (round 2) or "objects" (object positions)
    prompt: str
    answer: str
    images: torch.Tensor | None = None  # (3 views, 3, R, R) RGB in [0, 1]
    target: dict = field(default_factory=dict)
    text_loss: str = "all"  # TEXT_LOSSES; "none": the answer only teacher-forces the pointer's queries


class PlannerOutputError(ClapError):
    """The model's text is not a valid answer; `raw` is the text as generated."""

    def __init__(self, reason: str, raw: str):
        super().__init__(f"planner output not understood ({reason}): {raw!r}")
        self.reason, self.raw = reason, raw


class MalformedOutputError(PlannerOutputError):
    """Not JSON, or not the JSON asked for."""


class PixelOffImageError(PlannerOutputError):
    """A pixel position outside the image."""


def _dumps(obj) -> str:
    return json.dumps(obj, separators=(",", ":"), ensure_ascii=False)


def pixel_list(pixels: torch.Tensor | np.ndarray) -> list[list[int]]:
    """(3, 2) continuous pixels -> [[u, v], ...] rounded to the pixel they fall in."""
    return np.floor(np.asarray(pixels, dtype=np.float64) + 0.5).astype(int).tolist()


def round1_prompt(instruction: str, previous_step: str, options: PromptOptions) -> str:
    if options.last_step:
        return f"Task: {instruction}\nPrevious step: {previous_step}\nGive the plan of the current sub-task."
    return f"Task: {instruction}\nGive the plan."


def round1_answer(plan: list[str]) -> str:
    return _dumps({"plan": list(plan)})


def round2_prompt(instruction: str, plan: list[str], previous_step: str, options: PromptOptions) -> str:
    lines = [f"Plan: {_dumps(list(plan))}" if options.reason_plan else f"Task: {instruction}"]
    if options.last_step:
        lines.append(f"Previous step: {previous_step}")
    what = "the task-related objects, then the next step and its keypoint" if options.reason_objects \
        else "the next step and its keypoint"
    lines.append(f"Give {what}, as pixels in the top, front and side views.")
    return "\n".join(lines)


def round2_answer(objects: dict[str, list[list[int]]], step: str, keypoint: list[list[int]],
                  options: PromptOptions) -> str:
    answer = {"objects": objects} if options.reason_objects else {}
    return _dumps(answer | {"step": step, "keypoint": keypoint})


def objects_prompt(names: list[str]) -> str:
    return f"Find {_dumps(list(names))} as pixels in the top, front and side views."


def objects_answer(objects: dict[str, list[list[int]]]) -> str:
    return _dumps({"objects": objects})


def object_name_spans(answer: str) -> list[tuple[int, int]]:
    """(start, end) character spans of the object names in an objects answer, quotes excluded."""
    return [m.span(1) for m in _POINT_KEY.finditer(answer)]


def point_keys(answer: str) -> list[str]:
    """The key of every point value of an answer, in text order: the objects' names, then "keypoint"."""
    return [json.loads(f'"{m.group(1)}"') for m in _POINT_KEY.finditer(answer)]


def prompt_vocabulary() -> list[str]:
    """The prompts' fixed words, for the tiny tokenizer's corpus."""
    options = PromptOptions()
    return [round1_prompt("", "", options), round1_prompt("", "", PromptOptions(last_step=False)),
            round2_prompt("", [], "", options), round2_prompt("", [], "", PromptOptions(False, False, False)),
            objects_prompt([]), "the robot is currently at the initial state",
            round1_answer([""]), round2_answer({"": [[0, 0]]}, "", [[0, 0]], options)]


def _load(raw: str, keys: tuple[str, ...]) -> dict:
    try:
        value = json.loads(raw)
    except json.JSONDecodeError as e:
        raise MalformedOutputError(f"not JSON: {e.msg} at character {e.pos}", raw) from None
    if not isinstance(value, dict) or tuple(value) != keys:
        got = list(value) if isinstance(value, dict) else type(value).__name__
        raise MalformedOutputError(f"expected an object with keys {list(keys)}, got {got}", raw)
    return value


def _text(value, what: str, raw: str) -> str:
    if not isinstance(value, str) or not value.strip():
        raise MalformedOutputError(f"{what} is not a non-empty string", raw)
    return value


def _pixels(value, what: str, image_size: int, raw: str) -> torch.Tensor:
    ok = (isinstance(value, list) and len(value) == N_VIEWS
          and all(isinstance(p, list) and len(p) == 2 and all(type(c) is int for c in p) for p in value))
    if not ok:
        raise MalformedOutputError(f"{what} is not {N_VIEWS} [u, v] integer pixel pairs", raw)
    pixels = torch.tensor(value, dtype=torch.float64)
    if pixels.min() < 0 or pixels.max() > image_size - 1:
        raise PixelOffImageError(f"{what} has a pixel outside the {image_size} x {image_size} image", raw)
    return pixels


def parse_plan(raw: str) -> list[str]:
    plan = _load(raw, ("plan",))["plan"]
    if not isinstance(plan, list) or not plan:
        raise MalformedOutputError("plan is not a non-empty list", raw)
    return [_text(step, "a plan step", raw) for step in plan]


def _objects(value, image_size: int, raw: str) -> dict[str, torch.Tensor]:
    if not isinstance(value, dict):
        raise MalformedOutputError("objects is not a mapping of names to pixels", raw)
    return {_text(name, "an object name", raw): _pixels(p, f"object {name!r}", image_size, raw)
            for name, p in value.items()}


@dataclass
class Round2Answer:
    objects: dict[str, torch.Tensor]  # name -> (3, 2) pixels (empty without object reasoning)
    step: str
    keypoint_pixels: torch.Tensor  # (3, 2)


def parse_round2(raw: str, image_size: int, options: PromptOptions) -> Round2Answer:
    keys = (("objects",) if options.reason_objects else ()) + ("step", "keypoint")
    value = _load(raw, keys)
    objects = _objects(value["objects"], image_size, raw) if options.reason_objects else {}
    return Round2Answer(objects, _text(value["step"], "step", raw),
                        _pixels(value["keypoint"], "keypoint", image_size, raw))


def parse_objects(raw: str, image_size: int) -> dict[str, torch.Tensor]:
    return _objects(_load(raw, ("objects",))["objects"], image_size, raw)
