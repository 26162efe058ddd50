"""`clap collect`: expert demonstrations of the chosen variations (or, with `object_scenes`, object-position
scenes), several worker processes each with its own PyBullet client. Rerunning the same command resumes:
settled (variation, seed) pairs are skipped."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Iterator

from ..config import config_dict
from ..errors import SceneError
from ..parallel import run_jobs
from ..sim.cameras import CAMERA_NAMES, CameraConfig
from ..tasks.env import EnvConfig, process_env
from ..tasks.registry import select_variations
from .dataset import Dataset
from .episode import episode_filename, write_episode
from .object_scenes import object_scene_filename, record_object_scene, write_object_scene
from .recording import RecordingConfig, record_expert_episode


@dataclass(frozen=True)
class CollectConfig:
    level: str = "train"
    tasks: tuple[str, ...] = ()  # empty: every variation of the level
    episodes_per_variation: int = 20
    seed: int = 0  # episode i of a variation uses seed + i (GemBench: training data from seed 0)
    workers: int = 1
    image_size: int = 256
    cameras: tuple[str, ...] = CAMERA_NAMES
    followup_observations: int = 5
    followup_interval_s: float = 0.05
    object_scenes: int = 0  # > 0: record this many object-position scenes per variation instead of demonstrations

    @property
    def kind(self) -> str:
        return "object_scenes" if self.object_scenes else "episodes"

    @property
    def per_variation(self) -> int:
        return self.object_scenes or self.episodes_per_variation

    def __post_init__(self):
        if self.episodes_per_variation < 1:
            raise ValueError("episodes_per_variation must be at least 1")
        if self.workers < 1:
            raise ValueError("workers must be at least 1")
        if not 16 <= self.image_size <= 1024:
            raise ValueError("image_size must be between 16 and 1024")
        if self.object_scenes < 0:
            raise ValueError("object_scenes must be >= 0")
        if self.followup_observations < 0:
            raise ValueError("followup_observations must be >= 0")
        object.__setattr__(self, "tasks", tuple(self.tasks))
        object.__setattr__(self, "cameras", tuple(self.cameras))


@dataclass(frozen=True)
class EpisodeOutcome:
    variation: str
    seed: int
    success: bool
    reason: str = ""


def _env_config(config: CollectConfig) -> EnvConfig:
    return EnvConfig(cameras=CameraConfig(config.image_size, config.cameras))


def _collect_one(args) -> tuple[EpisodeOutcome, dict | None]:
    root, variation, seed, config = args
    env = process_env(variation, _env_config(config))
    if config.kind == "object_scenes":
        try:
            scene = record_object_scene(env, seed)
        except SceneError as e:
            return EpisodeOutcome(variation, seed, False, f"scene_error: {e}"), None
        write_object_scene(Path(root) / object_scene_filename(variation, seed), scene)
        return EpisodeOutcome(variation, seed, True), Dataset.object_scene_row(scene)
    rec = RecordingConfig(config.followup_observations, config.followup_interval_s)
    episode, reason = record_expert_episode(env, seed, rec)
    if episode is None:
        return EpisodeOutcome(variation, seed, False, reason), None
    write_episode(Path(root) / episode_filename(variation, seed), episode)
    return EpisodeOutcome(variation, seed, True), Dataset.episode_row(episode)


def plan_jobs(dataset: Dataset, config: CollectConfig) -> list[tuple[str, int]]:
    done = dataset.done(config.kind)
    return [(v, config.seed + i) for v in select_variations(config.level, config.tasks) for i in range(config.per_variation)
            if (v, config.seed + i) not in done]


def collect(out_dir: Path, config: CollectConfig) -> tuple[int, Iterator[EpisodeOutcome]]:
    """The number of episodes (or scenes) still to record and an iterator over their outcomes as they
    finish (each is on disk and in the index when yielded)."""
    variations = select_variations(config.level, config.tasks)  # validate names before touching the disk
    dataset = Dataset.create(out_dir, config.kind, config_dict(config) | {"variations": variations})
    jobs = plan_jobs(dataset, config)

    def run() -> Iterator[EpisodeOutcome]:
        args = [(str(out_dir), v, s, config) for v, s in jobs]
        for outcome, row in run_jobs(_collect_one, args, config.workers):
            if outcome.success:
                dataset.add(config.kind, row)
            else:
                dataset.add_failure(config.kind, outcome.variation, outcome.seed, outcome.reason)
            yield outcome

    return len(jobs), run()
