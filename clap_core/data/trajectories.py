"""Robot-trajectory samples for the planner's second round and for the actor.

A sample is one stored observation (a keyframe observation o_tk or one of the m follow-ups recorded on
the way from it) paired with the next keyframe: its action, step instruction, the previous step
instruction, the task-related objects with their positions, and the current sub-task's plan. It
carries the full-scene canonical views and the views zoomed around the target keypoint, whose centre
gets training-time noise (about +-5 cm) so that the actor learns to cope with an imperfect planner.
Augmentation moves cloud, keypoint, action, objects and gripper pose by one random rigid motion. Every
random draw comes from a generator seeded by (seed, draw, sample index), where the draw is the epoch (or
the epoch modulo a fixed pool of draws): the same sample is the same on any worker.

Building a sample costs about 50 ms on one CPU core, 70% of it rendering (bench/results/datasets.txt);
with a fixed pool of draws the rendered views can be cached on disk (`view_cache`), about 11 ms to read.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Iterable

import numpy as np
import torch

from ..config import config_dict
from ..errors import ClapError
from ..geometry import (AugmentConfig, CropZoom, RigidTransform, ViewGeometry, fuse, project, random_transform,
                        render_views)
from ..sim.action import Action
from .dataset import Dataset
from .episode import Episode, read_episode, read_observation
from .view_cache import ViewCache, records_key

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
    # None: new noise and augmentation in every epoch. K: a fixed pool of K draws per sample, epoch e
    # reuses draw e % K - what lets the views be cached (a sample without noise or augmentation has one).
    draws_per_sample: int | None = None
    # every observation this many times in one epoch, each copy its own draw (the paper's Table 5 counts about
    # 8.5 augmented samples per observation); with a pool, draws_per_sample must hold them all
    draws_per_epoch: int = 1
    zoom_views: bool = True  # False: no zoomed views (the planner reads only the full scene): half the rendering

    def __post_init__(self):
        if self.draws_per_sample is not None and self.draws_per_sample < 1:
            raise ValueError(f"draws_per_sample is None or at least 1, got {self.draws_per_sample}")
        if self.draws_per_epoch < 1:
            raise ValueError(f"draws_per_epoch must be at least 1, got {self.draws_per_epoch}")
        if self.draws_per_epoch > 1 and not self.random:
            raise ValueError("draws_per_epoch > 1 repeats identical samples without noise or augmentation")
        if self.draws_per_sample is not None and self.random and self.draws_per_epoch > self.draws_per_sample:
            raise ValueError(f"an epoch's {self.draws_per_epoch} draws per observation need a pool of at least as many "
                             f"(draws_per_sample {self.draws_per_sample})")

    @property
    def random(self) -> bool:
        return self.augment is not None or self.centre_noise > 0


@dataclass(frozen=True)
class _Ref:
    file: str
    observation: int
    action: int


class TrajectoryDataset(torch.utils.data.Dataset):
    """cache: a folder for a `ViewCache` of the rendered views (None: render every sample on the fly);
    with noise or augmentation it needs `config.draws_per_sample`. files: only these episode files (paths
    as in the index, e.g. from `split.split_episode_files`); None: all."""

    def __init__(self, root: Path | str, config: TrajectoryConfig = TrajectoryConfig(), cache: Path | str | None = None,
                 files: Iterable[str] | None = None):
        self.dataset, rows = Dataset.open(root, "episodes")
        self.layout = self.dataset.layout()
        self.config, self.epoch = config, 0
        self.refs: list[_Ref] = []
        self.episodes: dict[str, Episode] = {}
        if files is not None:
            chosen = set(files)
            rows = [row for row in rows if row["file"] in chosen]
        for row in rows:
            # metadata only (keyframes, plan: small), kept for every episode; observations are read one by one
            episode = self.episodes[row["file"]] = read_episode(self.dataset.root / row["file"], False, self.layout)
            followups_seen: dict[int, int] = {}
            for i, (k, is_key) in enumerate(zip(episode.obs_action, episode.obs_is_keyframe)):
                if not is_key:
                    followups_seen[int(k)] = followups_seen.get(int(k), 0) + 1
                    if followups_seen[int(k)] > config.followups:
                        continue
                self.refs.append(_Ref(row["file"], i, int(k)))
        self.cache = None
        if cache is not None:
            if config.random and config.draws_per_sample is None:
                raise ClapError("views can be cached only for a fixed pool of noise and augmentation draws: "
                                "set draws_per_sample (epoch e then reuses draw e % draws_per_sample)")
            self.cache = ViewCache(cache, {"samples": "trajectories", "config": config_dict(config),
                                           "records": records_key(self.dataset.root, rows)})

    def set_epoch(self, epoch: int) -> None:
        """New noise and augmentation draws for a new pass over the data."""
        self.epoch = epoch

    def draw(self, copy: int = 0) -> int:
        """Which draw of noise and augmentation this epoch's `copy` of its observations uses."""
        cfg = self.config
        if not cfg.random:
            return 0
        draw = self.epoch * cfg.draws_per_epoch + copy
        return draw if cfg.draws_per_sample is None else draw % cfg.draws_per_sample

    def __len__(self) -> int:
        return len(self.refs) * self.config.draws_per_epoch

    def ref_index(self, index: int) -> int:
        """The observation (index into `refs`) of sample `index`."""
        return index % len(self.refs)

    def __getitem__(self, index: int) -> dict:
        copy, index = divmod(index, len(self.refs))
        ref, cfg, draw = self.refs[index], self.config, self.draw(copy)
        rng = np.random.default_rng([cfg.seed, draw, index])
        episode: Episode = self.episodes[ref.file]
        keyframe = episode.keyframes[ref.action]
        action, transform = keyframe.action, None
        names = list(keyframe.objects)
        object_positions = np.array([keyframe.objects[n] for n in names], dtype=np.float64).reshape(-1, 3)
        if cfg.augment is not None:
            transform = random_transform(rng, cfg.augment, action)
            action, object_positions = transform.apply_action(action), transform.apply(object_positions)
        keypoint = np.asarray(action.position)
        centre = keypoint + rng.uniform(-cfg.centre_noise, cfg.centre_noise, 3)
        crop = CropZoom.around(centre, cfg.geometry, cfg.zoom)
        observed = self.cache.load(index, draw) if self.cache is not None else None
        if observed is None:
            observed = self._observe(ref, transform, crop)
            if self.cache is not None:
                self.cache.store(index, draw, observed)
        keypoint_t = torch.as_tensor(keypoint, dtype=torch.float32)
        zoomed_keypoint = crop.apply(keypoint_t)
        previous = episode.keyframes[ref.action - 1].step if ref.action > 0 else INITIAL_STEP
        sample = {f"views_{n}": getattr(observed["views"], n) for n in VIEW_FIELDS}
        if cfg.zoom_views:
            sample |= {f"zoom_{n}": getattr(observed["zoom"], n) for n in VIEW_FIELDS}
        sample |= {
            "action": torch.as_tensor(action.to_array(), dtype=torch.float32),
            "keypoint": keypoint_t,
            "keypoint_pixels": project(keypoint_t, cfg.geometry)[0],
            "zoom_centre": torch.as_tensor(centre, dtype=torch.float32),
            "zoom_keypoint": zoomed_keypoint,
            "zoom_keypoint_pixels": project(zoomed_keypoint, cfg.geometry)[0],
            "gripper_pose": observed["gripper_pose"],
            "gripper_open": observed["gripper_open"],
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

    def _observe(self, ref: _Ref, transform: RigidTransform | None, crop: CropZoom) -> dict:
        """What the sample takes from its observation (the part a view cache stores): full and zoomed
        views and the gripper state, moved by the augmentation."""
        geometry = self.config.geometry
        obs = read_observation(self.dataset.root / ref.file, ref.observation, self.layout)
        # As RVT-2: the whole cloud is moved, then the renderers crop it to the box. Cropped before the move,
        # the rotated box would have empty wedges where the scene outside the box belonged.
        bounds = geometry.bounds if transform is None else None
        cloud = fuse(obs["rgb"], obs["depth"], obs["intrinsics"], obs["extrinsics"], bounds)
        points, gripper_pose = cloud.points, obs["gripper_pose"]
        if transform is not None:
            points, gripper_pose = transform.apply(points), transform.apply_pose(gripper_pose)
        observed = {"views": render_views(points, cloud.colors, geometry),
                    "gripper_pose": torch.as_tensor(gripper_pose, dtype=torch.float32),
                    "gripper_open": torch.as_tensor(bool(obs["gripper_open"]))}
        if self.config.zoom_views:
            observed["zoom"] = crop.render(points, cloud.colors, geometry)
        return observed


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
