"""`clap train-actor`: the actor (or the RVT-2 baseline) as a job of the shared training loop.

    config = resolve_actor_config(preset="cpu", baseline=None, batch_size=32)   # lr scaled with the batch
    job = build_job(Path("data/"), config)                                      # held-out episodes: val
    train(job, "runs/actor", config.optim)

Samples come from the trajectory dataset (views zoomed around the true keypoint plus noise, SE(3)
augmentation, optionally the view cache); validation uses held-out episodes (`val_data_dir`, or
`val_fraction` of DATA_DIR's episodes by seed) with the same centre noise and no augmentation, and reports
translation error (cm, world frame), rotation error (degrees), gripper and ignore-collisions accuracy, and
for RVT-2 the coarse stage's keypoint error (cm).
"""

from __future__ import annotations

from dataclasses import replace
from pathlib import Path

import numpy as np
import torch
import torch.nn.functional as F

from ..data.dataset import Dataset
from ..data.split import split_episode_files
from ..data.trajectories import TrajectoryDataset, collate_trajectories
from ..errors import UsageError
from ..provenance import recorded_path
from ..geometry import CropZoom, lift_heatmaps
from ..config import config_dict
from ..training import resolve_job_config
from .config import ActorConfig
from .heads import HeadOutput, heatmap_loss, heatmap_targets
from .model import Actor, RVT2, proprioception
from .rotation import bins_to_quaternion, quaternion_to_bins, rotation_error_degrees

VIEW_FIELDS = ("rgb", "depth", "xyz", "mask")


class ActorSamples(torch.utils.data.Dataset):
    """Trajectory samples as the actor trains on them: views, language, proprioception, targets (heatmap
    pixels, rotation classes, flags) and the teacher-forced rotation classes with RVT-2's jitter, drawn from
    a generator seeded by (seed, epoch, index) like the dataset's own draws."""

    def __init__(self, trajectories: TrajectoryDataset, config: ActorConfig, jitter: bool):
        self.trajectories, self.config, self.jitter = trajectories, config, jitter

    def set_epoch(self, epoch: int) -> None:
        self.trajectories.set_epoch(epoch)

    def __len__(self) -> int:
        return len(self.trajectories)

    def __getitem__(self, index: int) -> dict:
        cfg, s = self.config, self.trajectories[index]
        geometry, action = cfg.geometry, s["action"]
        bins = quaternion_to_bins(action[3:7], cfg.rotation_bins)
        given = bins[:2]
        if self.jitter:
            low, high = cfg.rotation_jitter
            rng = np.random.default_rng([cfg.data_seed, self.trajectories.epoch, index, 1])
            given = (given + torch.as_tensor(rng.integers(low, high + 1, 2))) % cfg.rotation_bins
        crop = CropZoom.around(s["zoom_centre"], geometry, cfg.zoom)
        sample = {"action": action, "zoom_centre": s["zoom_centre"], "keypoint": s["keypoint"],
                  "text": s[cfg.language], "rotation_bins": bins, "rotation_given": given,
                  "zoom_proprio": proprioception(s["gripper_pose"], s["gripper_open"], geometry, crop),
                  "zoom_target_pixels": s["zoom_keypoint_pixels"]}
        sample |= {f"zoom_{n}": s[f"zoom_{n}"] for n in VIEW_FIELDS}
        if cfg.baseline == "rvt2":
            sample |= {f"views_{n}": s[f"views_{n}"] for n in VIEW_FIELDS}
            sample |= {"views_proprio": proprioception(s["gripper_pose"], s["gripper_open"], geometry),
                       "views_target_pixels": s["keypoint_pixels"]}
        return sample


def fine_losses(output: HeadOutput, batch: dict, config: ActorConfig) -> dict[str, torch.Tensor]:
    action = batch["action"]
    targets = heatmap_targets(batch["zoom_target_pixels"], config.view_size, config.heatmap_sigma)
    losses = {"translation": heatmap_loss(output.heatmaps, targets)}
    for axis, name in enumerate("xyz"):
        losses[f"rotation_{name}"] = F.cross_entropy(output.rotation[:, axis].float(), batch["rotation_bins"][:, axis])
    losses["gripper"] = F.cross_entropy(output.gripper.float(), (action[:, 7] > 0.5).long())
    losses["collision"] = F.cross_entropy(output.collision.float(), (action[:, 8] > 0.5).long())
    return losses


def fine_errors(output: HeadOutput, batch: dict, config: ActorConfig) -> dict[str, torch.Tensor]:
    """Per sample: translation error (cm, world frame), rotation error (deg), gripper and collision hits."""
    action, geometry = batch["action"], config.geometry
    point, _ = lift_heatmaps(output.heatmaps.float(), geometry)
    world = CropZoom.around(batch["zoom_centre"].to(point.dtype), geometry, config.zoom).invert(point)
    quaternion = bins_to_quaternion(output.rotation.argmax(dim=-1), config.rotation_bins).to(action.device)
    return {"translation_cm": (world - action[:, :3].to(point.dtype)).norm(dim=-1) * 100,
            "rotation_deg": rotation_error_degrees(quaternion, action[:, 3:7]),
            "gripper_accuracy": (output.gripper.argmax(-1) == (action[:, 7] > 0.5).long()).float(),
            "collision_accuracy": (output.collision.argmax(-1) == (action[:, 8] > 0.5).long()).float()}


class ActorJob:
    """The TrainingJob of the actor (baseline None) and of the RVT-2 baseline (baseline "rvt2")."""

    kind = "actor"

    def __init__(self, config: ActorConfig, data_dir: Path, val_data_dir: Path | None = None):
        self.config, self.data_dir = config, Path(data_dir)
        self.val_data_dir = Path(val_data_dir) if val_data_dir is not None else None
        Dataset.open(self.data_dir)  # a clear error for a missing or empty DATA_DIR
        if self.val_data_dir is not None:
            Dataset.open(self.val_data_dir)
            self.train_files, self.val_files = None, None
        else:
            self.train_files, self.val_files = split_episode_files(self.data_dir, config.val_fraction, config.data_seed)
        if config.cache is not None and config.draws_per_sample is None and (config.augment or config.centre_noise > 0):
            raise UsageError("cache needs draws_per_sample (a fixed pool of noise and augmentation draws to cache)")

    @property
    def model_class(self):
        return RVT2 if self.config.baseline == "rvt2" else Actor

    def config_dict(self) -> dict:
        plain = config_dict(self.config)
        plain.pop("optim")  # the loop records it beside the job's config
        return plain | {"data_dir": recorded_path(self.data_dir), "val_data_dir": recorded_path(self.val_data_dir)}

    def build_model(self) -> torch.nn.Module:
        return self.model_class(self.config)

    def trainable_parameters(self, model: torch.nn.Module) -> list[torch.nn.Parameter]:
        return [p for p in model.parameters() if p.requires_grad]

    def train_dataset(self) -> ActorSamples:
        data = TrajectoryDataset(self.data_dir, self.config.trajectory_config(), self.config.cache, self.train_files)
        return ActorSamples(data, self.config, jitter=True)

    def val_dataset(self) -> ActorSamples | None:
        """Held-out episodes with the training's centre noise (the actor is given the true keypoint plus
        noise), one fixed draw, no augmentation."""
        if self.val_data_dir is None and not self.val_files:
            return None
        trajectory = self.config.trajectory_config()
        trajectory = replace(trajectory, augment=None, draws_per_sample=1)
        root = self.val_data_dir or self.data_dir
        return ActorSamples(TrajectoryDataset(root, trajectory, self.config.cache, self.val_files), self.config,
                            jitter=False)

    def collate(self, samples: list) -> dict:
        return collate_trajectories(samples)

    def loss(self, model: torch.nn.Module, batch: dict) -> tuple[torch.Tensor, dict[str, float]]:
        output = model(batch)
        if self.config.baseline == "rvt2":
            coarse_targets = heatmap_targets(batch["views_target_pixels"], self.config.view_size, self.config.heatmap_sigma)
            parts = {"coarse_translation": heatmap_loss(output["coarse"].heatmaps, coarse_targets)}
            parts |= fine_losses(output["fine"], batch, self.config)
        else:
            parts = fine_losses(output, batch, self.config)
        total = sum(parts.values())
        return total, {k: float(v.detach()) for k, v in parts.items()}

    def validate(self, model: torch.nn.Module, loader) -> dict[str, float]:
        sums: dict[str, float] = {}
        count = 0
        geometry = self.config.geometry
        for batch in loader:
            output = model(batch)
            if self.config.baseline == "rvt2":
                keypoint, _ = lift_heatmaps(output["coarse"].heatmaps.float(), geometry)
                errors = fine_errors(output["fine"], batch, self.config)
                errors["coarse_keypoint_cm"] = (keypoint - batch["keypoint"].to(keypoint.dtype)).norm(dim=-1) * 100
            else:
                errors = fine_errors(output, batch, self.config)
            for name, values in errors.items():
                sums[name] = sums.get(name, 0.0) + float(values.sum())
            count += len(batch["action"])
        return {name: total / max(count, 1) for name, total in sums.items()}

    def save_model(self, model: torch.nn.Module, directory: Path) -> None:
        model.save_pretrained(directory)

    def load_model(self, directory: Path) -> torch.nn.Module:
        return self.model_class.from_pretrained(directory)


def reference_metrics(job: ActorJob) -> dict[str, float]:
    """What the validation metrics are worth without a model, on the job's validation samples:
    `mean_action/*` predicts the training actions' mean position, their mean orientation (quaternions with
    w >= 0, averaged and normalised) and the majority gripper and collision flags; `zoom_centre/` takes the
    centre the actor is given (the true keypoint plus noise) as the position."""
    val = job.val_dataset()
    if val is None:
        raise UsageError("reference metrics need validation data (val_data_dir or val_fraction > 0)")
    train = job.train_dataset().trajectories
    actions = torch.as_tensor(np.stack([train.episodes[r.file].keyframes[r.action].action.to_array()
                                        for r in train.refs]), dtype=torch.float32)
    mean_quaternion = torch.nn.functional.normalize(actions[:, 3:7].mean(0), dim=0)
    sums, count = {}, 0
    for i in range(len(val)):
        sample = val[i]
        action, centre = sample["action"], sample["zoom_centre"]
        errors = {"mean_action/translation_cm": (actions[:, :3].mean(0) - action[:3]).norm() * 100,
                  "mean_action/rotation_deg": rotation_error_degrees(mean_quaternion, action[3:7]),
                  "mean_action/gripper_accuracy": float((actions[:, 7].mean() > 0.5) == (action[7] > 0.5)),
                  "mean_action/collision_accuracy": float((actions[:, 8].mean() > 0.5) == (action[8] > 0.5)),
                  "zoom_centre/translation_cm": (centre - action[:3]).norm() * 100}
        for name, value in errors.items():
            sums[name] = sums.get(name, 0.0) + float(value)
        count += 1
    return {name: total / count for name, total in sums.items()}


def build_job(data_dir: Path, config: ActorConfig, val_data_dir: Path | None = None) -> ActorJob:
    return ActorJob(config, data_dir, val_data_dir)


def resolve_actor_config(preset: str | None = "cpu", config: Path | None = None, *, baseline: str | None = None,
                         encoders: str | None = None, siglip: str | None = None, dinov2: str | None = None,
                         inputs: str | None = None,
                         steps: int | None = None, epochs: float | None = None, batch_size: int | None = None,
                         lr: float | None = None, val_every: int | None = None,
                         device: str | None = None, seed: int | None = None) -> ActorConfig:
    """Defaults, preset (examples/configs/actor-<preset>.yaml, or rvt2-<preset>.yaml with baseline rvt2),
    the user's YAML, then the flags. A batch size given without a learning rate scales the resolved lr
    linearly (the paper's 0.0024 is for batch 192)."""
    if baseline not in (None, "rvt2"):
        raise UsageError(f"--baseline is rvt2 or absent, got {baseline!r}")
    kind = "rvt2" if baseline == "rvt2" else "actor"
    overrides = {"encoders": encoders, "siglip": siglip, "dinov2": dinov2, "inputs": inputs}
    optim = {"steps": steps, "epochs": epochs, "val_every": val_every, "device": device, "seed": seed}
    resolved = resolve_job_config(ActorConfig, kind, preset, config, overrides, optim)
    if batch_size is not None or lr is not None:
        scaled = lr if lr is not None else resolved.optim.lr * batch_size / resolved.optim.batch_size
        optim |= {"batch_size": batch_size, "lr": scaled}
        resolved = resolve_job_config(ActorConfig, kind, preset, config, overrides, optim)
    return resolved
