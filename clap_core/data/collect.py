"""`clap collect`: expert demonstrations of the chosen variations (or, with `object_scenes`, object-position
scenes), several worker processes each with its own PyBullet client. Rerunning the same command resumes:
settled (variation, seed) pairs are skipped, after a check of the kept records' files: a damaged one
(missing, truncated, unreadable) is reported by name, dropped from the index and recorded again, as is
the record whose index line an interruption tore. The collector holds the dataset folder's lock
(clap_core.folder_lock) from its first write to its last: a second collector on the folder is refused."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Callable, Iterator

from ..config import config_dict
from ..errors import SceneError, UsageError
from ..folder_lock import FolderLock
from ..parallel import run_jobs
from ..provenance import provenance
from ..sim.cameras import CAMERA_NAMES, IMAGE_SIZES, CameraConfig
from ..sim.world import check_renderer
from ..tasks.env import EnvConfig, process_env
from ..tasks.object_library import LIBRARY_ID
from ..tasks.registry import select_variations
from ..validation import check_at_least, check_ray, check_seed, check_selection, parse_level, prepare_output_dir
from .dataset import Dataset
from .episode import episode_filename, write_episode
from .object_scenes import object_scene_filename, record_object_scene, write_object_scene
from .recording import RecordingConfig, record_expert_episode


@dataclass(frozen=True)
class CollectConfig:
    level: str | None = None  # train | l1..l4 (also 1..4); exclusive with tasks; neither: train
    tasks: tuple[str, ...] = ()  # the variations (ids or task names); empty: every variation of the level
    episodes_per_variation: int = 20
    seed: int = 0  # episode i of a variation uses seed + i (GemBench: training data from seed 0)
    workers: int = 1
    image_size: int = 256
    cameras: tuple[str, ...] = CAMERA_NAMES
    renderer: str = "tiny"  # clap_core.sim.world.RENDERERS: tiny (PyBullet's CPU renderer) | egl
    followup_observations: int = 5
    followup_interval_s: float = 0.05
    object_scenes: int = 0  # > 0: record this many object-position scenes per variation instead of demonstrations
    library_scenes: int = 0  # > 0: record this many object-position scenes of the object library (the grounding corpus)
    ray: str | None = None  # a Ray address (parallel_ray): one task per episode there instead of `workers`

    @property
    def kind(self) -> str:
        return "object_scenes" if self.object_scenes or self.library_scenes else "episodes"

    @property
    def per_variation(self) -> int:
        return self.library_scenes or self.object_scenes or self.episodes_per_variation

    @property
    def variations(self) -> list[str]:
        return [LIBRARY_ID] if self.library_scenes else select_variations(self.level, self.tasks)

    def __post_init__(self):
        object.__setattr__(self, "tasks", tuple(self.tasks))
        object.__setattr__(self, "cameras", tuple(self.cameras))
        check_selection(self.level, self.tasks)
        if self.level is not None or not self.tasks:
            object.__setattr__(self, "level", parse_level(self.level or "train"))
        check_seed(self.seed)
        for name, low in (("episodes_per_variation", 1), ("workers", 1), ("object_scenes", 0),
                          ("library_scenes", 0), ("followup_observations", 0)):
            check_at_least(name, getattr(self, name), low)
        if self.library_scenes and (self.object_scenes or self.tasks):
            raise UsageError("library_scenes records the object library's own scenes: it takes no tasks and no object_scenes")
        check_at_least("image_size", self.image_size, IMAGE_SIZES.start, IMAGE_SIZES.stop - 1)
        check_renderer(self.renderer)
        check_ray(self.ray, self.workers)


@dataclass(frozen=True)
class EpisodeOutcome:
    variation: str
    seed: int
    success: bool
    reason: str = ""


def _env_config(config: CollectConfig) -> EnvConfig:
    return EnvConfig(cameras=CameraConfig(config.image_size, config.cameras), renderer=config.renderer)


def _collect_one(args) -> tuple[EpisodeOutcome, dict | None]:
    root, variation, seed, config = args
    env = process_env(variation, _env_config(config))
    if config.kind == "object_scenes":
        try:
            scene = record_object_scene(env, seed)
        except SceneError as e:
            return EpisodeOutcome(variation, seed, False, f"scene_error: {e}"), None
        path = Path(root) / object_scene_filename(variation, seed)
        write_object_scene(path, scene)
        return EpisodeOutcome(variation, seed, True), Dataset.object_scene_row(scene) | {"bytes": path.stat().st_size}
    rec = RecordingConfig(config.followup_observations, config.followup_interval_s)
    episode, reason = record_expert_episode(env, seed, rec)
    if episode is None:
        return EpisodeOutcome(variation, seed, False, reason), None
    path = Path(root) / episode_filename(variation, seed)
    write_episode(path, episode)
    return EpisodeOutcome(variation, seed, True), Dataset.episode_row(episode) | {"bytes": path.stat().st_size}


def plan_jobs(dataset: Dataset, config: CollectConfig) -> list[tuple[str, int]]:
    done = dataset.done(config.kind)
    return [(v, config.seed + i) for v in config.variations for i in range(config.per_variation)
            if (v, config.seed + i) not in done]


def collect(out_dir: Path, config: CollectConfig, on_damaged: Callable[[str, str], None] | None = None
            ) -> tuple[int, Iterator[EpisodeOutcome]]:
    """The number of episodes (or scenes) still to record and an iterator over their outcomes as they
    finish (each is on disk and in the index when yielded). Kept records found damaged are queued again,
    each reported to `on_damaged(file, why)` first."""
    variations = config.variations  # validate names before touching the disk
    lock = FolderLock(prepare_output_dir(out_dir, "dataset folder"), "dataset folder").acquire()
    try:
        report = on_damaged or (lambda file, why: None)
        for file, why in Dataset(out_dir).repair():
            report(file, why)
        dataset = Dataset.create(out_dir, config.kind, config_dict(config) | {"variations": variations,
                                                                              "provenance": provenance()})
        for file, why in dataset.drop_damaged(config.kind):
            report(file, why)
        jobs = plan_jobs(dataset, config)
    except BaseException:
        lock.release()
        raise

    def run() -> Iterator[EpisodeOutcome]:
        args = [(str(out_dir), v, s, config) for v, s in jobs]
        try:
            if config.ray is None:
                results = run_jobs(_collect_one, args, config.workers, describe=_describe)
            else:
                from ..parallel_ray import run_tasks
                results = run_tasks(_collect_one, args, config.ray)
            for outcome, row in results:
                if outcome.success:
                    dataset.add(config.kind, row)
                else:
                    dataset.add_failure(config.kind, outcome.variation, outcome.seed, outcome.reason)
                yield outcome
        finally:
            lock.release()

    return len(jobs), run()


def _describe(args) -> str:
    _, variation, seed, _ = args
    return f"{variation} seed {seed}"
