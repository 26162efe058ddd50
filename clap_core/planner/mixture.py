"""The planner's training data: conversations drawn from the three datasets, mixed with configurable weights.

- robot trajectories: every kept observation (a keyframe observation or one of its m follow-ups) gives a
  round-2 conversation (views + plan + previous step -> objects, step, keypoint); every keyframe gives a
  round-1 conversation (task + previous step -> the current sub-task's plan), text only, read from the
  episode's metadata without rendering anything;
- language plans: round-1 conversations for every instruction paraphrase and plan paraphrase, at a
  position in the plan drawn per epoch (the previous step decides the sub-task asked for);
- round 1 of either source, with the share `recolour` (the planner's `plan_recolour`), has its colours
  redrawn per epoch (`language_plans.recolour`): text only, so no view contradicts it;
- object positions: views -> the named objects' pixels, from the training levels' scenes and, as its own
  source, the object library's.

A weight is how many passes over its dataset one epoch makes: 1 takes every sample once, 0.5 a seeded
half (redrawn each epoch), 2 every sample twice.
"""

from __future__ import annotations

import numpy as np
import torch

from ..data.language_plans import LanguagePlanDataset, recolour
from ..data.object_positions import ObjectPositionDataset
from ..data.trajectories import INITIAL_STEP, TrajectoryDataset
from ..geometry import ViewGeometry
from . import prompts
from .prompts import Conversation, PromptOptions, pixel_list


def _flat(plan: list[list[str]]) -> list[str]:
    return [step for sub in plan for step in sub]


def _pixels(pixels: torch.Tensor, geometry: ViewGeometry) -> list[list[int]]:
    # a point on the box's far faces projects half a pixel past the last one: it belongs to the last pixel
    return np.clip(pixel_list(pixels), 0, geometry.resolution - 1).tolist()


class StepConversations(torch.utils.data.Dataset):
    """Round 2 from every trajectory sample; objects outside the scene box (off the images) are left out."""

    def __init__(self, trajectories: TrajectoryDataset, options: PromptOptions):
        self.trajectories, self.options = trajectories, options
        self.geometry = trajectories.config.geometry

    def set_epoch(self, epoch: int) -> None:
        self.trajectories.set_epoch(epoch)

    def __len__(self) -> int:
        return len(self.trajectories)

    def __getitem__(self, index: int) -> Conversation:
        s = self.trajectories[index]
        episode = self.trajectories.episodes[self.trajectories.refs[self.trajectories.ref_index(index)].file]
        plan = s["subtask_plan"] if self.options.last_step else _flat(episode.plan)
        objects = {name: _pixels(s["object_pixels"][name], self.geometry) for name, p in s["objects"].items()
                   if bool(self.geometry.inside(p))}
        keypoint = _pixels(s["keypoint_pixels"], self.geometry)
        return Conversation(
            "step", prompts.round2_prompt(s["instruction"], plan, s["previous_step"], self.options),
            prompts.round2_answer(objects, s["step"], keypoint, self.options), images=s["views_rgb"],
            target={"step": s["step"], "keypoint": s["keypoint"], "keypoint_pixels": keypoint, "objects": objects})


class TrajectoryPlanConversations(torch.utils.data.Dataset):
    """Round 1 from the episodes' keyframes (one per episode without the previous step: it would repeat)."""

    def __init__(self, trajectories: TrajectoryDataset, options: PromptOptions, recolour: float = 0.0, seed: int = 0):
        self.episodes, self.options, self.recolour, self.seed, self.epoch = \
            trajectories.episodes, options, recolour, seed, 0
        self.items = [(file, k) for file, ep in self.episodes.items()
                      for k in (range(len(ep.keyframes)) if options.last_step else [0])]

    def set_epoch(self, epoch: int) -> None:
        self.epoch = epoch

    def __len__(self) -> int:
        return len(self.items)

    def __getitem__(self, index: int) -> Conversation:
        file, k = self.items[index]
        episode = self.episodes[file]
        previous = episode.keyframes[k - 1].step if k > 0 else INITIAL_STEP
        plan = episode.plan[episode.keyframes[k].subtask] if self.options.last_step else _flat(episode.plan)
        rng = np.random.default_rng([self.seed, self.epoch, index, 1])
        return _plan_conversation(episode.id, episode.instruction, previous, plan, self.options, self.recolour, rng)


def _plan_conversation(variation: str, instruction: str, previous: str, plan: list[str], options: PromptOptions,
                       recolour_share: float = 0.0, rng: np.random.Generator | None = None) -> Conversation:
    if recolour_share > 0 and rng.random() < recolour_share:
        instruction, previous, *plan = recolour([instruction, previous, *plan], variation.rsplit("+", 1)[0], rng)
    return Conversation("plan", prompts.round1_prompt(instruction, previous, options), prompts.round1_answer(plan),
                        target={"plan": list(plan)})


class LanguagePlanConversations(torch.utils.data.Dataset):
    """Round 1 from the language-plan dataset: each epoch, each sample at a step drawn from (seed, epoch, index)."""

    def __init__(self, plans: LanguagePlanDataset, options: PromptOptions, seed: int, recolour: float = 0.0):
        self.plans, self.options, self.seed, self.recolour, self.epoch = plans, options, seed, recolour, 0

    def set_epoch(self, epoch: int) -> None:
        self.epoch = epoch

    def __len__(self) -> int:
        return len(self.plans)

    def __getitem__(self, index: int) -> Conversation:
        sample = self.plans[index]
        rng = np.random.default_rng([self.seed, self.epoch, index])
        if not self.options.last_step:
            return _plan_conversation(sample.variation, sample.instruction, INITIAL_STEP, _flat(sample.plan),
                                      self.options, self.recolour, rng)
        subtask_of = [m for m, sub in enumerate(sample.plan) for _ in sub]
        steps = _flat(sample.plan)
        j = int(rng.integers(len(steps)))
        previous = steps[j - 1] if j > 0 else INITIAL_STEP
        return _plan_conversation(sample.variation, sample.instruction, previous, sample.plan[subtask_of[j]],
                                  self.options, self.recolour, rng)


class ObjectConversations(torch.utils.data.Dataset):
    """The object-position scenes: named objects -> their pixels (objects outside the box left out).
    `text_loss` (prompts.TEXT_LOSSES): which answer tokens the language model learns; "none" trains the pointer
    only (the names still form its queries)."""

    def __init__(self, scenes: ObjectPositionDataset, text_loss: str = "all"):
        self.scenes, self.text_loss = scenes, text_loss

    def __len__(self) -> int:
        return len(self.scenes)

    def __getitem__(self, index: int) -> Conversation:
        s = self.scenes[index]
        objects = {name: _pixels(px, self.scenes.geometry)
                   for name, px, inside in zip(s["object_names"], s["object_pixels"], s["object_inside"]) if inside}
        return Conversation("objects", prompts.objects_prompt(list(objects)), prompts.objects_answer(objects),
                            images=s["views_rgb"], target={"objects": objects}, text_loss=self.text_loss)


class Mixture(torch.utils.data.Dataset):
    """Sources with weights (passes per epoch), concatenated; the loop's sampler shuffles. Its length is
    fixed; which samples a fractional weight takes is redrawn per epoch from the seed."""

    def __init__(self, sources: dict[str, tuple[torch.utils.data.Dataset, float]], seed: int = 0):
        self.sources = {name: (ds, w) for name, (ds, w) in sources.items() if w > 0 and len(ds) > 0}
        self.seed = seed
        self.set_epoch(0)

    def set_epoch(self, epoch: int) -> None:
        self.index: list[tuple[str, int]] = []
        for n, (name, (ds, weight)) in enumerate(self.sources.items()):
            if hasattr(ds, "set_epoch"):
                ds.set_epoch(epoch)
            whole, count = int(weight), int(round(weight * len(ds)))
            chosen = np.tile(np.arange(len(ds)), whole)
            rest = np.random.default_rng([self.seed, epoch, n]).permutation(len(ds))[:count - len(chosen)]
            self.index += [(name, int(i)) for i in np.concatenate([chosen, np.sort(rest)])]

    def counts(self) -> dict[str, int]:
        """Samples per source in one epoch."""
        out: dict[str, int] = {}
        for name, _ in self.index:
            out[name] = out.get(name, 0) + 1
        return out

    def __len__(self) -> int:
        return len(self.index)

    def __getitem__(self, i: int) -> Conversation:
        name, j = self.index[i]
        return self.sources[name][0][j]
