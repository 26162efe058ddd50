"""Robot-trajectory samples for the planner's second round and for the actor.

A sample is one stored observation (a keyframe observation o_tk or one of the m follow-ups recorded on
the way from it) paired with the next keyframe: its action, step instruction, the previous step
instruction, the task-related objects with their positions, and the current sub-task's plan. It
carries the full-scene canonical views and the views zoomed around the target keypoint, whose centre
gets training-time noise (about +-5 cm) so that the actor learns to cope with an imperfect planner.
Augmentation moves cloud, keypoint, action and objects by one random rigid motion. Every random draw
comes from a generator seeded by (seed, epoch, sample index): the same sample is the same on any worker.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import torch

from ..geometry import AugmentConfig, CropZoom, ViewGeometry, augment_sample, fuse, project, render_views
from ..sim.action import Action
from .dataset import Dataset
from .episode import Episode, read_episode, read_observation

INITIAL_STEP = "the robot is currently at the initial state"
VIEW_FIELDS = ("rgb", "xyz", "depth", "mask")


@dataclass(frozen=True)
class TrajectoryConfig:
    followups: int = 5  # follow-up observations used per keyframe (<= what was recorded)
    zoom: float = 4.0
    centre_noise: float = 0.05  # m, uniform per axis, added to the zoom centre
    augment: AugmentConfig | None = field(default_factory=AugmentConfig)  # None: no augmentation
    geometry: ViewGeometry = field(default_factory=ViewGeometry)
    seed: int = 0


@dataclass(frozen=True)
class _Ref:
    file: str
    observation: int
    action: int


class TrajectoryDataset(torch.utils.data.Dataset):
    def __init__(self, root: Path | str, config: TrajectoryConfig = TrajectoryConfig()):
        self.dataset, self.config, self.epoch = Dataset(root), config, 0
        self.refs: list[_Ref] = []
        self.episodes: dict[str, Episode] = {}
        for row in self.dataset.index():
            # metadata only (keyframes, plan: small), kept for every episode; observations are read one by one
            episode = self.episodes[row["file"]] = read_episode(self.dataset.root / row["file"], with_observations=False)
            followups_seen: dict[int, int] = {}
            for i, (k, is_key) in enumerate(zip(episode.obs_action, episode.obs_is_keyframe)):
                if not is_key:
                    followups_seen[int(k)] = followups_seen.get(int(k), 0) + 1
                    if followups_seen[int(k)] > config.followups:
                        continue
                self.refs.append(_Ref(row["file"], i, int(k)))

    def set_epoch(self, epoch: int) -> None:
        """New noise and augmentation draws for a new pass over the data."""
        self.epoch = epoch

    def __len__(self) -> int:
        return len(self.refs)

    def __getitem__(self, index: int) -> dict:
        ref, cfg = self.refs[index], self.config
        rng = np.random.default_rng([cfg.seed, self.epoch, index])
        episode: Episode = self.episodes[ref.file]
        obs = read_observation(self.dataset.root / ref.file, ref.observation)
        keyframe = episode.keyframes[ref.action]
        cloud = fuse(obs["rgb"], obs["depth"], obs["intrinsics"], obs["extrinsics"], cfg.geometry.bounds)
        points, action = cloud.points, keyframe.action
        names = list(keyframe.objects)
        object_positions = np.array([keyframe.objects[n] for n in names], dtype=np.float64).reshape(-1, 3)
        keypoint = np.asarray(action.position)
        if cfg.augment is not None:
            points, keypoint, action, transform = augment_sample(points, keypoint, action, rng, cfg.augment)
            object_positions = transform.apply(object_positions)
        centre = keypoint + rng.uniform(-cfg.centre_noise, cfg.centre_noise, 3)
        crop = CropZoom.around(centre, cfg.geometry, cfg.zoom)
        full = render_views(points, cloud.colors, cfg.geometry)
        zoomed = crop.render(points, cloud.colors, cfg.geometry)
        keypoint_t = torch.as_tensor(keypoint, dtype=torch.float32)
        zoomed_keypoint = crop.apply(keypoint_t)
        previous = episode.keyframes[ref.action - 1].step if ref.action > 0 else INITIAL_STEP
        sample = {f"views_{n}": getattr(full, n) for n in VIEW_FIELDS}
        sample |= {f"zoom_{n}": getattr(zoomed, n) for n in VIEW_FIELDS}
        sample |= {
            "action": torch.as_tensor(action.to_array(), dtype=torch.float32),
            "keypoint": keypoint_t,
            "keypoint_pixels": project(keypoint_t, cfg.geometry)[0],
            "zoom_centre": torch.as_tensor(centre, dtype=torch.float32),
            "zoom_keypoint": zoomed_keypoint,
            "zoom_keypoint_pixels": project(zoomed_keypoint, cfg.geometry)[0],
            "gripper_pose": torch.as_tensor(obs["gripper_pose"], dtype=torch.float32),
            "gripper_open": torch.as_tensor(bool(obs["gripper_open"])),
            "objects": {n: torch.as_tensor(p, dtype=torch.float32) for n, p in zip(names, object_positions)},
            "object_pixels": {n: project(torch.as_tensor(p, dtype=torch.float32), cfg.geometry)[0]
                              for n, p in zip(names, object_positions)},
            "instruction": episode.instruction,
            "step": keyframe.step,
            "previous_step": previous,
            "subtask_plan": episode.plan[keyframe.subtask],
            "variation": episode.id,
            "is_keyframe": bool(episode.obs_is_keyframe[ref.observation]),
        }
        return sample


def collate_trajectories(batch: list[dict]) -> dict:
    """Tensors stacked along a new batch axis; strings, plans and object dicts as lists."""
    out = {}
    for key, value in batch[0].items():
        values = [b[key] for b in batch]
        out[key] = torch.stack(values) if isinstance(value, torch.Tensor) else values
    return out


def action_in_zoom(sample: dict, zoom: float = 4.0, geometry: ViewGeometry = ViewGeometry()) -> Action:
    """The sample's target action in the zoomed frame (as the actor predicts it)."""
    crop = CropZoom.around(sample["zoom_centre"].numpy(), geometry, zoom)
    return crop.apply_action(Action.from_array(sample["action"].numpy()))
