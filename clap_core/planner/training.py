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
from ..data.language_plans import LanguagePlanDataset
from ..data.object_positions import ObjectPositionDataset
from ..data.split import split_episode_files
from ..data.trajectories import TrajectoryConfig, TrajectoryDataset
from ..errors import UsageError
from ..geometry import AugmentConfig, ViewGeometry, point_from_pixels, project
from ..tasks.registry import level_variations
from ..config import config_dict
from . import prompts
from .config import PlannerConfig
from .encoding import Encoder
from .mixture import (LanguagePlanConversations, Mixture, ObjectConversations, StepConversations,
                      TrajectoryPlanConversations)
from .model import (TINY, add_lora, build_tiny, load_planner, load_pretrained, load_processor, save_planner,
                    tiny_processor)
from .prompts import PlannerOutputError
from .session import generate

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
                                 "(object_levels); collect some or pass --no-object-positions")
        if self.val_data_dir is not None:
            Dataset.open(self.val_data_dir, "episodes")
            self.files = {kind: (None, None) for kind in ("episodes", "object_scenes")}
        else:
            self.files = {kind: split_episode_files(self.data_dir, config.val_fraction, config.seed, kind)
                          for kind in ("episodes", "object_scenes")}
        self.processor = tiny_processor(config.image_size) if config.model == TINY \
            else load_processor(config.model, config.image_size)
        self.encoder = Encoder(self.processor)
        self._train: Mixture | None = None
        self._baseline: dict[str, np.ndarray] | None = None

    def config_dict(self) -> dict:
        planner = config_dict(self.config)
        del planner["optim"]  # the loop records it beside the job
        return {"planner": planner, "data_dir": str(self.data_dir),
                "val_data_dir": None if self.val_data_dir is None else str(self.val_data_dir)}

    # --- the model
    def build_model(self) -> torch.nn.Module:
        cfg = self.config
        if cfg.model == TINY:
            model = build_tiny(self.processor, cfg.seed)  # every weight trains
        else:
            model = add_lora(load_pretrained(cfg.model), cfg.lora_rank, cfg.lora_alpha, cfg.train_vision)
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
                                                train_vision=cfg.train_vision))

    # --- the data
    def _trajectories(self, root: Path, files, augment: bool) -> TrajectoryDataset:
        cfg = self.config
        traj = TrajectoryConfig(followups=cfg.followups, centre_noise=0.0, augment=AugmentConfig() if augment else None,
                                geometry=self.geometry, seed=cfg.seed, zoom_views=False,
                                draws_per_sample=cfg.view_draws if augment else None)
        cache = root / CACHE_FOLDER if cfg.view_cache else None
        return TrajectoryDataset(root, traj, cache=cache, files=files)

    def _object_variations(self) -> set[str]:
        return {v for level in self.config.object_levels for v in level_variations(level)}

    def _object_scenes(self, root: Path, files) -> ObjectPositionDataset:
        wanted = self._object_variations()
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
                sources["trajectory_plans"] = (TrajectoryPlanConversations(trajectories, options), cfg.trajectory_weight)
            if cfg.language_plans:
                plans = LanguagePlanDataset(cfg.plan_levels, cfg.plan_paraphrases, cfg.seed)
                sources["language_plans"] = (LanguagePlanConversations(plans, options, cfg.seed),
                                             cfg.language_plan_weight)
            if cfg.object_positions:
                scenes = ObjectConversations(self._object_scenes(self.data_dir, self.files["object_scenes"][0]))
                sources["object_positions"] = (scenes, cfg.object_position_weight)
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
            sources["objects"] = ObjectConversations(self._object_scenes(root, scenes))
        # a seeded subset of each kind: validation generates, which costs far more than a training step
        return Mixture({name: (ds, min(1.0, cfg.val_samples / max(1, len(ds)))) for name, ds in sources.items()},
                       cfg.seed)

    def collate(self, samples: list[prompts.Conversation]) -> dict:
        return self.encoder.training_batch(samples) | {"conversations": samples}

    # --- training and validation
    def loss(self, model: torch.nn.Module, batch: dict) -> tuple[torch.Tensor, dict[str, float]]:
        out = model(**{k: batch[k] for k in MODEL_INPUTS if k in batch})
        return out.loss, {"answer_tokens": float((batch["labels"] != -100).sum())}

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
        cfg, geometry = self.config, self.geometry
        baseline = self.baseline_keypoints()
        everywhere = np.mean(list(baseline.values()), axis=0)
        tally: dict[str, list[float]] = {}

        def add(name, value):
            tally.setdefault(name, []).append(float(value))

        for batch in loader:
            for conv in batch["conversations"]:
                raw, _ = generate(model, self.encoder, conv, cfg.max_new_tokens)
                try:
                    if conv.kind == "plan":
                        add("plan_exact_match", prompts.parse_plan(raw) == conv.target["plan"])
                        add("parsed", 1)
                        continue
                    if conv.kind == "objects":
                        objects = prompts.parse_objects(raw, cfg.image_size)
                    else:
                        answer = prompts.parse_round2(raw, cfg.image_size, self.config.prompt_options)
                        objects = answer.objects
                except PlannerOutputError:
                    add("parsed", 0)
                    if conv.kind != "objects":
                        add(f"{conv.kind}_exact_match", 0)
                    continue
                add("parsed", 1)
                for name, truth in conv.target["objects"].items():
                    if name in objects:
                        add("object_px", _pixel_error(objects[name], truth))
                if conv.kind != "step":
                    continue
                add("step_exact_match", answer.step == conv.target["step"])
                truth = conv.target["keypoint"].double()
                add("keypoint_px", _pixel_error(answer.keypoint_pixels, conv.target["keypoint_pixels"]))
                add("keypoint_cm", 100 * torch.linalg.norm(point_from_pixels(answer.keypoint_pixels, geometry) - truth))
                guess = torch.as_tensor(baseline.get(conv.target["step"], everywhere))
                add("baseline_keypoint_cm", 100 * torch.linalg.norm(guess - truth))
                guess_pixels = project(guess, geometry)[0]
                add("baseline_keypoint_px", _pixel_error(guess_pixels, conv.target["keypoint_pixels"]))
        return {name: float(np.mean(values)) for name, values in tally.items()}


def _pixel_error(predicted, truth) -> float:
    """Mean over the views of the pixel distance."""
    diff = torch.as_tensor(predicted, dtype=torch.float64) - torch.as_tensor(truth, dtype=torch.float64)
    return float(torch.linalg.norm(diff, dim=-1).mean())


def build_job(data_dir: Path | str, config: PlannerConfig, val_data_dir: Path | str | None = None) -> PlannerJob:
    """What `clap finetune-planner` runs: a checked job (a bad DATA_DIR or model is a UsageError, exit 2)."""
    return PlannerJob(config, data_dir, val_data_dir)
