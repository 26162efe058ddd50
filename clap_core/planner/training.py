"""Fine-tuning the planner with the shared training loop: `PlannerJob` is its TrainingJob.

    job = build_job(data_dir, resolve_planner_config("cpu", steps=100))
    train(job, run_dir, job.config.optim)

Held-out data: `val_data_dir` (collected with GemBench's validation seed) or, without it, whole episodes
(and object scenes) of `data_dir` held out by seed. Validation generates greedily, as inference does, on
at most `val_samples` conversations of each kind, and reports step-instruction and plan exact match, the
keypoint's error in pixels (mean over views) and in cm (3D, through the views), the objects' pixel error
(objects named as in the truth), the share of answers that parse, and a baseline: the training set's mean
keypoint of the true step instruction.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import torch

from ..data.dataset import Dataset
from ..data.language_plans import LanguagePlanDataset, recolour_choices
from ..data.object_positions import ObjectPositionDataset
from ..data.split import split_episode_files
from ..data.trajectories import TrajectoryConfig, TrajectoryDataset
from ..errors import UsageError
from ..geometry import AugmentConfig, ViewGeometry, point_from_pixels, project
from ..tasks.levels import TRAIN
from ..tasks.object_library import LIBRARY_ID
from ..tasks.training_objects import as_table, held_out_pairs, pairs_of
from ..tasks.registry import level_variations
from ..config import config_dict
from ..provenance import recorded_path
from . import prompts
from .config import PlannerConfig
from .encoding import Encoder
from .mixture import (LanguagePlanConversations, Mixture, ObjectConversations, StepConversations,
                      TrajectoryPlanConversations)
from .model import (TINY, add_lora, answer_loss, answer_only, build_tiny, load_planner, load_pretrained,
                    load_processor, save_planner, tiny_processor, tokenizer_sources)
from .decoding import Answer, Decoder
from .prompts import PlannerOutputError

CACHE_FOLDER = ".planner-cache"
MODEL_INPUTS = ("input_ids", "attention_mask", "mm_token_type_ids", "labels", "pixel_values", "image_grid_thw")


class PlannerJob:
    kind = "planner"

    def __init__(self, config: PlannerConfig, data_dir: Path | str, val_data_dir: Path | str | None = None):
        self.config = config
        self.data_dir = Path(data_dir).resolve()
        self.val_data_dir = Path(val_data_dir).resolve() if val_data_dir is not None else None
        self.geometry = ViewGeometry(resolution=config.image_size)
        # every input is checked here, before the loop writes anything: datasets first (cheap), then the model
        Dataset.open(self.data_dir, "episodes")
        if config.object_positions:
            _, rows = Dataset.open(self.data_dir, "object_scenes")
            wanted = self._object_variations()
            if not any(r["id"] in wanted for r in rows):
                raise UsageError(f"{self.data_dir} holds no object scene of the levels {', '.join(config.object_levels)} "
                                 "(object_levels) or of the object library; collect some or pass --no-object-positions")
        if self.val_data_dir is not None:
            Dataset.open(self.val_data_dir, "episodes")
            self.files = {kind: (None, None) for kind in ("episodes", "object_scenes")}
        else:
            self.files = {kind: split_episode_files(self.data_dir, config.val_fraction, config.seed, kind)
                          for kind in ("episodes", "object_scenes")}
        self.processor = tiny_processor(config.image_size, config.patch_size, config.tokenizer_spaces) if config.model == TINY \
            else load_processor(config.model, config.image_size)
        self.encoder = Encoder(self.processor)
        self._train: Mixture | None = None
        self._baseline: dict[str, np.ndarray] | None = None

    def config_dict(self) -> dict:
        planner = config_dict(self.config)
        del planner["optim"]  # the loop records it beside the job
        recorded = {"planner": planner, "data_dir": recorded_path(self.data_dir),
                    "val_data_dir": recorded_path(self.val_data_dir),
                    "grounding_vocabulary": self.grounding_vocabulary()}
        if self.config.model == TINY:
            recorded["tokenizer_sources"] = tokenizer_sources()
        return recorded

    def grounding_vocabulary(self) -> dict:
        """What the planner was shown with pixels to ground: the variations of its training episodes and
        object scenes, and every object name they put in an answer (a from-scratch planner knows no other);
        with `plan_recolour`, also the colours each task's round-1 conversations may be redrawn to."""
        sources = self.train_dataset().sources
        episodes, names = set(), set()
        for episode in sources["steps"][0].trajectories.episodes.values():
            episodes.add(episode.id)
            names |= {name for kf in episode.keyframes for name in kf.objects}
        variations = set(episodes)
        for scene in (scene for name in ("object_positions", "object_library") if name in sources
                      for scene in sources[name][0].scenes.scenes):
            variations.add(f"{scene.task}+{scene.variation}")
            names |= set(scene.objects)
        library = {name for scene in sources["object_library"][0].scenes.scenes for name in scene.objects} \
            if "object_library" in sources else set()
        vocabulary: dict = {"variations": sorted(variations), "objects": sorted(names),
                            "object_library_pairs": as_table(pairs_of(library)),
                            # the clean protocol's check, recorded: both empty for a GemBench figure
                            "test_level_variations": sorted(variations - set(TRAIN) - {LIBRARY_ID}),
                            "held_out_pairs_shown": as_table(pairs_of(names) & held_out_pairs())}
        if self.config.plan_recolour > 0:
            planned = set(episodes) if "trajectory_plans" in sources else set()
            if "language_plans" in sources:
                planned |= {s.variation for s in sources["language_plans"][0].plans.samples}
            vocabulary["plan_colours"] = {task: list(recolour_choices(task))
                                          for task in sorted({v.rsplit("+", 1)[0] for v in planned})}
        return vocabulary

    # --- the model
    def build_model(self) -> torch.nn.Module:
        cfg = self.config
        if cfg.model == TINY:
            model = build_tiny(self.processor, cfg.seed, cfg.image_size, cfg.pointer_head, cfg.pointer_weight,
                               cfg.pointer_offsets)  # all trains
        else:
            model = add_lora(load_pretrained(cfg.model), cfg.lora_rank, cfg.lora_alpha, cfg.vision)
        return self._checkpointing(model)

    def _checkpointing(self, model):
        if self.config.gradient_checkpointing:  # non-reentrant: works with frozen inputs (LoRA) as they are
            model.activation_checkpointing_enable(activation_checkpointing_kwargs={"use_reentrant": False})
        return model

    def trainable_parameters(self, model: torch.nn.Module) -> list[torch.nn.Parameter]:
        return [p for p in model.parameters() if p.requires_grad]

    def save_model(self, model: torch.nn.Module, directory: Path) -> None:
        save_planner(model, self.processor, directory)

    def load_model(self, directory: Path) -> torch.nn.Module:
        cfg = self.config
        return self._checkpointing(load_planner(directory, None if cfg.model == TINY else cfg.model, trainable=True,
                                                vision=cfg.vision))

    # --- the data
    def _trajectories(self, root: Path, files, augment: bool) -> TrajectoryDataset:
        cfg = self.config
        traj = TrajectoryConfig(followups=cfg.followups, centre_noise=0.0, augment=AugmentConfig() if augment else None,
                                geometry=self.geometry, seed=cfg.seed, zoom_views=False,
                                draws_per_sample=cfg.view_draws if augment else None,
                                draws_per_epoch=cfg.trajectory_draws if augment else 1)
        cache = root / CACHE_FOLDER if cfg.view_cache else None
        return TrajectoryDataset(root, traj, cache=cache, files=files)

    def _level_variations(self) -> set[str]:
        return {v for level in self.config.object_levels for v in level_variations(level)}

    def _object_variations(self) -> set[str]:
        return self._level_variations() | {LIBRARY_ID} if self.config.object_library else self._level_variations()

    def _object_scenes(self, root: Path, files, wanted: set[str]) -> ObjectPositionDataset:
        rows = [r for r in Dataset(root).index("object_scenes") if r["id"] in wanted]
        chosen = [r["file"] for r in rows] if files is None else sorted(set(files) & {r["file"] for r in rows})
        cache = root / CACHE_FOLDER if self.config.view_cache else None
        return ObjectPositionDataset(root, self.geometry, cache=cache, files=chosen)

    def train_dataset(self) -> Mixture:
        if self._train is None:
            cfg, options = self.config, self.config.prompt_options
            trajectories = self._trajectories(self.data_dir, self.files["episodes"][0], cfg.augment)
            sources = {"steps": (StepConversations(trajectories, options), cfg.trajectory_weight)}
            if cfg.reason_plan:
                sources["trajectory_plans"] = (TrajectoryPlanConversations(trajectories, options, cfg.plan_recolour,
                                                                           cfg.seed), cfg.trajectory_weight)
            if cfg.language_plans:
                plans = LanguagePlanDataset(cfg.plan_levels, cfg.plan_paraphrases, cfg.seed)
                sources["language_plans"] = (LanguagePlanConversations(plans, options, cfg.seed, cfg.plan_recolour),
                                             cfg.language_plan_weight)
            if cfg.object_positions:
                files = self.files["object_scenes"][0]
                sources["object_positions"] = (
                    ObjectConversations(self._object_scenes(self.data_dir, files, self._level_variations())),
                    cfg.object_position_weight)
                if cfg.object_library:
                    sources["object_library"] = (
                        ObjectConversations(self._object_scenes(self.data_dir, files, {LIBRARY_ID}),
                                            text_loss=cfg.object_library_text_loss), cfg.object_library_weight)
            self._train = Mixture(sources, cfg.seed)
        return self._train

    def val_dataset(self) -> Mixture | None:
        cfg, options = self.config, self.config.prompt_options
        root = self.val_data_dir or self.data_dir
        episodes, scenes = self.files["episodes"][1], self.files["object_scenes"][1]
        if episodes == []:
            return None
        trajectories = self._trajectories(root, episodes, augment=False)
        sources = {"steps": StepConversations(trajectories, options)}
        if cfg.reason_plan:
            sources["plans"] = TrajectoryPlanConversations(trajectories, options)
        if cfg.object_positions and Dataset(root).index("object_scenes") and scenes != []:
            sources["objects"] = ObjectConversations(self._object_scenes(root, scenes, self._object_variations()))
        # a seeded subset of each kind: validation generates, which costs far more than a training step
        return Mixture({name: (ds, min(1.0, cfg.val_samples / max(1, len(ds)))) for name, ds in sources.items()},
                       cfg.seed)

    def collate(self, samples: list[prompts.Conversation]) -> dict:
        return self.encoder.training_batch(samples) | {"conversations": samples}

    # --- training and validation
    def loss(self, model: torch.nn.Module, batch: dict) -> tuple[torch.Tensor, dict[str, float]]:
        parts = {"answer_tokens": float((batch["labels"] != -100).sum())}
        inputs = {k: batch[k] for k in MODEL_INPUTS if k in batch}
        if not self.config.pointer_head:
            inputs, targets = answer_only(inputs)
            return answer_loss(model(**inputs).logits, targets), parts
        out = model(**inputs, **{k: batch[k] for k in POINTER_INPUTS})
        return out["loss"], parts | {"text_loss": float(out["text_loss"]), "pointer_loss": float(out["pointer_loss"])}

    def baseline_keypoints(self) -> dict[str, np.ndarray]:
        """The mean keypoint of every step instruction over the training episodes (unaugmented)."""
        if self._baseline is None:
            sums: dict[str, list] = {}
            for episode in self.train_dataset().sources["steps"][0].trajectories.episodes.values():
                for kf in episode.keyframes:
                    sums.setdefault(kf.step, []).append(np.asarray(kf.action.position))
            self._baseline = {step: np.mean(points, axis=0) for step, points in sums.items()}
        return self._baseline

    def validate(self, model: torch.nn.Module, loader) -> dict[str, float]:
        """Generated answers scored against the truth (see `score_answers`), and the image check: the
        teacher-forced loss of the image conversations with their views and with another sample's views."""
        decoder, tally = Decoder.for_config(model, self.encoder, self.config), Tally()
        for batch in loader:
            for conv in batch["conversations"]:
                score_answer(tally, conv, decoder.answer(conv), self.config, self.geometry, self.baseline_keypoints())
            image_rows = [c for c in batch["conversations"] if c.images is not None]
            if len(image_rows) > 1:
                shuffled = [prompts.Conversation(c.kind, c.prompt, c.answer, image_rows[i - 1].images)
                            for i, c in enumerate(image_rows)]
                for name, convs in (("image_loss", image_rows), ("image_loss_shuffled_views", shuffled)):
                    with torch.no_grad():
                        loss, _ = self.loss(model, _to(self.collate(convs), next(model.parameters()).device))
                    tally.add(name, float(loss))
        return tally.summary()


POINTER_INPUTS = ("pointer_rows", "pointer_tokens", "pointer_images", "pointer_targets")


def _to(batch: dict, device) -> dict:
    return {k: v.to(device) if isinstance(v, torch.Tensor) else v for k, v in batch.items()}


class Tally:
    """Values per metric; `summary` gives means, and medians and 90th percentiles of the `DISTRIBUTIONS`."""

    DISTRIBUTIONS = ("keypoint_cm", "keypoint_px", "object_cm", "object_px", "keypoint_cm_views_mean",
                     "object_cm_views_mean")

    def __init__(self):
        self.values: dict[str, list[float]] = {}

    def add(self, name: str, value) -> None:
        self.values.setdefault(name, []).append(float(value))

    def summary(self) -> dict[str, float]:
        out = {name: float(np.mean(v)) for name, v in self.values.items()}
        for name in self.DISTRIBUTIONS:
            if name in self.values:
                out[f"{name}_median"] = float(np.median(self.values[name]))
                out[f"{name}_p90"] = float(np.percentile(self.values[name], 90))
        out |= {f"{name}_count": float(len(v)) for name, v in self.values.items() if name in ("parsed", "keypoint_cm",
                                                                                               "object_cm")}
        return out


def score_answer(tally: Tally, conv: prompts.Conversation, answer: Answer, cfg: PlannerConfig, geometry: ViewGeometry,
                 baseline: dict[str, np.ndarray]) -> None:
    """One validation answer's metrics: parse rate; plan and step exact match; the keypoint's error in pixels
    (mean over views) and cm (3D through the views, each view weighed by the pointer's spread as the session
    lifts it), over all answers and over those whose step is right; the same for the keypoint as the text
    wrote it (keypoint_text_cm: differs from keypoint_cm under a pointer head); the 3D errors with the views
    weighed alike (keypoint_cm_views_mean, object_cm_views_mean: what the spread buys); the baseline (the
    training mean keypoint of a step instruction, the mean of all where unseen) under the true step and
    under the step the model chose; each object's error, overall and per object name."""
    try:
        if conv.kind == "plan":
            tally.add("plan_exact_match", prompts.parse_plan(answer.text) == conv.target["plan"])
            tally.add("parsed", 1)
            return
        if conv.kind == "objects":
            objects = prompts.parse_objects(answer.text, cfg.image_size)
        else:
            parsed = prompts.parse_round2(answer.text, cfg.image_size, cfg.prompt_options)
            objects = parsed.objects
    except PlannerOutputError:
        tally.add("parsed", 0)
        if conv.kind != "objects":
            tally.add(f"{conv.kind}_exact_match", 0)
        return
    tally.add("parsed", 1)
    spreads = answer.spread_by_key()
    for name, truth in conv.target["objects"].items():
        if name in objects:
            point = point_from_pixels(torch.as_tensor(truth, dtype=torch.float64), geometry)
            px = _pixel_error(objects[name], truth)
            cm = _cm(objects[name], point, geometry, spreads.get(name))
            for key, value in (("object_px", px), ("object_cm", cm), (f"object_cm/{name}", cm),
                               ("object_cm_views_mean", _cm(objects[name], point, geometry))):
                tally.add(key, value)
    if conv.kind != "step":
        return
    everywhere = np.mean(list(baseline.values()), axis=0)
    right = parsed.step == conv.target["step"]
    tally.add("step_exact_match", right)
    truth, truth_px = conv.target["keypoint"].double(), conv.target["keypoint_pixels"]
    px = _pixel_error(parsed.keypoint_pixels, truth_px)
    cm = _cm(parsed.keypoint_pixels, truth, geometry, spreads.get("keypoint"))
    tally.add("keypoint_px", px)
    tally.add("keypoint_cm", cm)
    tally.add("keypoint_cm_views_mean", _cm(parsed.keypoint_pixels, truth, geometry))
    if right:
        tally.add("keypoint_cm_step_right", cm)
    if answer.generated != answer.text:
        written = prompts.parse_round2(answer.generated, cfg.image_size, cfg.prompt_options).keypoint_pixels
        tally.add("keypoint_text_cm", _cm(written, truth, geometry))
    for name, step in (("baseline_keypoint", conv.target["step"]), ("baseline_keypoint_model_step", parsed.step)):
        guess = torch.as_tensor(baseline.get(step, everywhere))
        tally.add(f"{name}_cm", 100 * float(torch.linalg.norm(guess - truth)))
        tally.add(f"{name}_px", _pixel_error(project(guess, geometry)[0], truth_px))


def _cm(pixels, point: torch.Tensor, geometry: ViewGeometry, spread=None) -> float:
    """3D distance in cm between the point (3, 2) pixels give through the views (weighed by `spread`) and `point`."""
    return 100 * float(torch.linalg.norm(point_from_pixels(torch.as_tensor(pixels, dtype=torch.float64), geometry,
                                                           spread=spread) - point))


def _pixel_error(predicted, truth) -> float:
    """Mean over the views of the pixel distance."""
    diff = torch.as_tensor(predicted, dtype=torch.float64) - torch.as_tensor(truth, dtype=torch.float64)
    return float(torch.linalg.norm(diff, dim=-1).mean())


def build_job(data_dir: Path | str, config: PlannerConfig, val_data_dir: Path | str | None = None) -> PlannerJob:
    """What `clap finetune-planner` runs: a checked job (a bad DATA_DIR or model is a UsageError, exit 2)."""
    return PlannerJob(config, data_dir, val_data_dir)
