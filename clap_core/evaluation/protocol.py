"""GemBench's evaluation protocol: for each test seed and variation, a number of episodes of at most
`max_steps` keyframe actions; one JSON line per (seed, variation) as soon as it is complete, so that an
interrupted evaluation resumes where it stopped.

Episode i of test seed s starts from scene seed `s * 1000 + i`: deterministic, and far from the
training seeds (0, 1, 2, ... for `clap collect`). So a finished folder extends: more seeds add their units,
more episodes run episodes n.. of each unit and append the unit's line again with all of them (the summary
reads each unit's line with the most episodes, the first of those); fewer episodes than the folder holds are
refused.

The evaluation holds its results folder's lock (clap_core.folder_lock) while it writes, cuts a torn last
line of results.jsonl before appending (the unit runs again) and writes config.json once the policy has
loaded and run (a command that cannot start leaves nothing that blocks the corrected one).

On Ray a learned policy's models may live on model servers (clap_core.policy.model_server) that the tasks'
policies call; model_servers.jsonl then gets one line per session with what the servers answered.
"""

from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path
from typing import Callable, Iterator

from ..config import config_dict
from ..provenance import provenance, recorded_path
from ..errors import CorruptDataError, UsageError
from ..files import append_jsonl, read_jsonl, repair_jsonl, write_json_atomic
from ..folder_lock import FolderLock
from ..validation import (check_at_least, check_model_servers, check_ray, check_seeds, check_selection, parse_level,
                          prepare_output_dir, resolve_device)
from ..policy.base import Policy
from ..planner.decoding import check_decoding
from ..policy.registry import (ORACLE, POLICIES, check_policy_options, describe_policy, make_policy,
                               policy_cameras, served_options)
from ..sim.cameras import IMAGE_SIZES, CameraConfig
from ..sim.world import check_renderer
from ..tasks.env import EnvConfig, process_env
from ..tasks.registry import level_of, select_variations
from ..parallel import run_jobs
from ..parallel_ray import import_ray
from .episode import EpisodeResult, run_episode
from .video import VideoRecorder

RESULTS, CONFIG = "results.jsonl", "config.json"
SERVED = "model_servers.jsonl"  # a line per session run with model servers: what they answered (requests, batches)
# Ray tasks of a policy on CUDA without model servers share a GPU four ways, each with its own copy of the models
# (as `--workers 4 --device cuda` does on one machine)
RAY_GPU_SHARE = 0.25
# settings that must match for a results folder to be resumed or extended: the same policy, checkpoints and
# protocol (episodes and seeds may grow)
SAME_RUN = ("policy", "planner", "actor", "checkpoint", "decoding", "max_steps", "image_size", "renderer")
# what a config.json written before a setting was recorded ran with
UNRECORDED = {"renderer": "tiny"}


@dataclass(frozen=True)
class EvalConfig:
    level: str | None = None  # train | l1..l4 (also 1..4); exclusive with tasks; neither: train
    tasks: tuple[str, ...] = ()  # the variations (ids or task names); empty: every variation of the level
    policy: str = "expert"
    seeds: tuple[int, ...] = (200, 300, 400, 500, 600)
    episodes: int = 20
    max_steps: int = 25
    workers: int = 1
    videos: int = 0  # keep mp4s of the first K episodes of each variation (first seed)
    image_size: int | None = None  # camera px; None: what the policy's models were trained on (else 256)
    renderer: str | None = None  # tiny | egl (clap_core.sim.world); None: the policy's training data's (else tiny)
    # the run folders the policy is built from: planner and actor (or "oracle") for clap, checkpoint for rvt2
    planner: str | None = None
    actor: str | None = None
    checkpoint: str | None = None
    device: str = "auto"  # where the policy's models run: auto (CUDA if there is one) | cpu | cuda
    decoding: str = "grammar"  # the planner's: grammar (every answer parses) | free (strict parsing)
    ray: str | None = None  # a Ray address (parallel_ray): one task per (seed, variation) there instead of `workers`
    # under `ray`, model servers (clap_core.policy.model_server) holding a learned policy's models for every task;
    # None: one per GPU of the cluster with device cuda, one on cpu; 0: every task loads its own
    model_servers: int | None = None

    def __post_init__(self):
        object.__setattr__(self, "tasks", tuple(self.tasks))
        object.__setattr__(self, "seeds", check_seeds(self.seeds))
        check_selection(self.level, self.tasks)
        if self.level is not None or not self.tasks:
            object.__setattr__(self, "level", parse_level(self.level or "train"))
        if self.policy not in POLICIES:
            raise UsageError(f"unknown policy {self.policy!r}; available: {', '.join(POLICIES)}")
        for name, low in (("episodes", 1), ("max_steps", 1), ("workers", 1), ("videos", 0)):
            check_at_least(name, getattr(self, name), low)
        if self.image_size is not None:
            check_at_least("image_size", self.image_size, IMAGE_SIZES.start, IMAGE_SIZES.stop - 1)
        for name in ("planner", "actor", "checkpoint"):  # run folders recorded relative under the working directory
            value = getattr(self, name)
            if value is not None:
                object.__setattr__(self, name, str(value) if str(value) == ORACLE else recorded_path(value))
        check_policy_options(self.policy, self.policy_options())
        cameras = policy_cameras(self.policy, self.policy_options(),
                                 {"image_size": self.image_size, "renderer": self.renderer})
        for setting, value in cameras.items():
            object.__setattr__(self, setting, value)
        check_renderer(self.renderer)
        object.__setattr__(self, "device", resolve_device(self.device))
        check_decoding(self.decoding)
        check_ray(self.ray, self.workers)
        check_model_servers(self.model_servers, self.ray, served_options(self.policy, self.policy_options()))

    def policy_options(self) -> dict:
        return {"planner": self.planner, "actor": self.actor, "checkpoint": self.checkpoint}


def scene_seed(seed: int, episode: int) -> int:
    return seed * 1000 + episode


RESULT_KEYS = ("variation_id", "level", "seed", "episodes", "successes", "rate")


def read_results(out_dir: Path) -> list[dict]:
    """The results lines, each checked (its keys, 1 episode or more, successes within them, the rate their
    share): a forged or damaged line is a CorruptDataError naming it, before any episode runs. A partial last
    line (an interrupted append) is left to the writer's repair: its unit runs again."""
    path = Path(out_dir) / RESULTS
    rows = read_jsonl(path)
    for n, row in enumerate(rows, 1):
        missing = [key for key in RESULT_KEYS if not isinstance(row, dict) or key not in row]
        if missing:
            raise CorruptDataError(f"{path} row {n} has no {', '.join(missing)}: the results are damaged")
        episodes, successes = row["episodes"], row["successes"]
        counts = all(isinstance(v, int) and not isinstance(v, bool) for v in (episodes, successes, row["seed"]))
        if not counts or episodes < 1 or not 0 <= successes <= episodes or row["rate"] != successes / episodes:
            raise CorruptDataError(f"{path} row {n}: {successes!r} successes of {episodes!r} episodes at rate "
                                   f"{row['rate']!r} is no result: the results are damaged")
    return rows


def select_units(rows: list[dict], units: list[tuple[str, int]] | None) -> list[dict]:
    """One line of each (variation, seed) unit in `units` (all units when None), in the order units first
    appear: the one with the most episodes (a folder extended to more episodes appends the unit again), the
    first of those."""
    wanted = None if units is None else set(units)
    chosen: dict[tuple[str, int], dict] = {}
    for row in rows:
        unit = (row["variation_id"], row["seed"])
        if (wanted is None or unit in wanted) and (unit not in chosen or row["episodes"] > chosen[unit]["episodes"]):
            chosen[unit] = row
    return list(chosen.values())


def units_of(config: EvalConfig) -> list[tuple[str, int]]:
    """The (variation, test seed) units a config evaluates: one results line each."""
    variations = select_variations(config.level, config.tasks)
    return [(v, s) for s in config.seeds for v in variations]


def read_saved_config(out_dir: Path) -> dict | None:
    path = Path(out_dir) / CONFIG
    if not path.exists():
        return None
    try:
        saved = json.loads(path.read_text())
    except (json.JSONDecodeError, UnicodeDecodeError):
        saved = None
    if not isinstance(saved, dict):
        raise CorruptDataError(f"{path} is not a valid evaluation config (not a JSON object); "
                               "use another --out, or remove the folder to start over")
    return saved


@dataclass(frozen=True)
class EpisodeJob:
    variation: str
    seed: int
    episode: int
    video: str | None  # path of the mp4 to keep, if any


_worker_policy: tuple[tuple, Policy] | None = None  # (what it was built from, the policy): one per worker


def _policy(config: EvalConfig, policy_factory, server=None) -> Policy:
    """The worker's policy, built on its first job (its models from `server`, a model server, if one is given); a
    worker that serves another evaluation (a Ray worker is reused across tasks) builds that one's."""
    global _worker_policy
    key = (policy_factory, server, config.policy, config.device, config.decoding,
           tuple(config.policy_options().items()))
    if _worker_policy is None or _worker_policy[0] != key:
        if policy_factory:
            policy = policy_factory()
        else:
            models = None
            if server is not None:
                from ..policy.model_server import served_models
                models = served_models(server)
            policy = make_policy(config.policy, device=config.device, decoding=config.decoding, models=models,
                                 **config.policy_options())
        _worker_policy = key, policy
    return _worker_policy[1]


def _run_job(args, server=None) -> tuple[EpisodeJob, EpisodeResult]:
    job, config, policy_factory = args
    policy = _policy(config, policy_factory, server)
    env = process_env(job.variation, EnvConfig(cameras=CameraConfig(config.image_size), renderer=config.renderer))
    video = VideoRecorder(env, size=min(config.image_size, 256), panel=policy.video_panel) if job.video else None
    result = run_episode(env, policy, scene_seed(job.seed, job.episode), config.max_steps,
                         after_reset=video.attach if video else None)
    if video:
        video.write(Path(job.video))
    return job, result


def _run_unit(args) -> list[tuple[EpisodeJob, EpisodeResult]]:
    """The episodes of one (seed, variation): a Ray task, its policy's models on `server` if one is given."""
    jobs, config, policy_factory, server = args
    return [_run_job((job, config, policy_factory), server) for job in jobs]


def _episode_results(jobs: list[EpisodeJob], config: EvalConfig, policy_factory, servers: list
                     ) -> Iterator[tuple[EpisodeJob, EpisodeResult]]:
    """(job, result) as episodes finish: in worker processes, or by (seed, variation) on Ray, the units dealt
    round the model servers."""
    if config.ray is None:
        yield from run_jobs(_run_job, [(job, config, policy_factory) for job in jobs], config.workers,
                            describe=lambda args: f"{args[0].variation} seed {args[0].seed} episode {args[0].episode}")
        return
    from ..parallel_ray import run_tasks
    units: dict[tuple[str, int], list[EpisodeJob]] = {}
    for job in jobs:
        units.setdefault((job.variation, job.seed), []).append(job)
    gpus = RAY_GPU_SHARE if config.device == "cuda" and not servers else 0  # served tasks run no model
    tasks = [(unit, config, policy_factory, servers[i % len(servers)] if servers else None)
             for i, unit in enumerate(units.values())]
    for results in run_tasks(_run_unit, tasks, config.ray, gpus):
        yield from results


def _model_servers(config: EvalConfig, policy_factory) -> list:
    """The model servers the Ray tasks use, started (none without Ray, for the expert, with a policy_factory or
    with model_servers 0)."""
    if config.ray is None or policy_factory is not None or config.model_servers == 0 \
            or not served_options(config.policy, config.policy_options()):
        return []
    from ..parallel_ray import connect
    from ..policy.model_server import server_count, start_servers
    ray = connect(config.ray)
    return start_servers(ray, server_count(ray, config.model_servers, config.device), config.policy,
                         config.policy_options(), config.device, config.decoding)


def _reset_worker_policy():
    global _worker_policy
    _worker_policy = None


def evaluate(out_dir: Path, config: EvalConfig, policy_factory: Callable[[], Policy] | None = None,
             report: Callable[[str], None] | None = None
             ) -> tuple[int, Iterator[tuple[EpisodeResult, dict | None]]]:
    """The number of episodes to run and an iterator over (episode result, the (seed, variation) row
    when that unit became complete and was appended to results.jsonl, else None). `report(message)` is
    told of a repair (a torn last line of results.jsonl cut off)."""
    out_dir = Path(out_dir)
    variations = select_variations(config.level, config.tasks)
    # what the policy was trained on (data, language-plan levels) is recorded with the results
    resolved = config_dict(config) | {"variations": variations,
                                      "policy_runs": describe_policy(config.policy, config.policy_options()),
                                      "provenance": provenance()}
    lock = FolderLock(prepare_output_dir(out_dir, "results folder"), "results folder").acquire()
    try:
        previous = read_saved_config(out_dir)
        saved = None if previous is None else UNRECORDED | previous
        if saved is not None and {k: saved.get(k) for k in SAME_RUN} != {k: resolved[k] for k in SAME_RUN}:
            raise UsageError(f"{out_dir} holds an evaluation with other settings ({out_dir / CONFIG}); use another --out")
        if previous is not None and previous.get("episodes", 0) > config.episodes:
            raise UsageError(f"{out_dir} holds {previous['episodes']} episodes per variation and seed; ask for at "
                             f"least as many (more extend it), or use another --out")
        cut = repair_jsonl(out_dir / RESULTS)
        if cut and report is not None:
            report(f"{out_dir / RESULTS}: {cut}; its unit runs again")
        held = {(r["variation_id"], r["seed"]): r for r in select_units(read_results(out_dir), None)}
    except BaseException:
        lock.release()
        raise
    start = {unit: held[unit]["episodes"] if unit in held else 0 for unit in units_of(config)}
    first_seed = min(config.seeds)
    jobs = [EpisodeJob(v, s, i, str(out_dir / "videos" / v / f"seed{s}_episode{i:02d}.mp4")
                       if s == first_seed and i < config.videos else None)
            for (v, s), first in start.items() for i in range(first, config.episodes)]

    def run():
        pending: dict[tuple[str, int], list[EpisodeResult]] = {}
        if config.workers == 1:
            _reset_worker_policy()  # this process's cached policy may be another run's
        configured, servers = False, []
        try:
            if not jobs:
                write_json_atomic(out_dir / CONFIG, resolved)
            else:
                servers = _model_servers(config, policy_factory)
                resolved["model_servers"] = len(servers)  # the number that ran (the default's: the cluster's)
            for job, result in _episode_results(jobs, config, policy_factory, servers):
                if not configured:  # the policy has loaded and run an episode
                    write_json_atomic(out_dir / CONFIG, resolved)
                    configured = True
                unit = pending.setdefault((job.variation, job.seed), [])
                unit.append(result)
                row = None
                if start[(job.variation, job.seed)] + len(unit) == config.episodes:
                    earlier = held.get((job.variation, job.seed), {}).get("episode_records", [])
                    row = unit_row(job.variation, job.seed,
                                   earlier + [episode_record(e) for e in sorted(unit, key=lambda r: r.seed)])
                    append_jsonl(out_dir / RESULTS, row)
                    del pending[(job.variation, job.seed)]
                yield result, row
            if servers:
                from ..policy.model_server import served_counters
                append_jsonl(out_dir / SERVED, served_counters(import_ray(), servers))
        finally:
            if servers:
                for server in servers:
                    import_ray().kill(server)
            lock.release()

    return len(jobs), run()


def episode_record(e: EpisodeResult) -> dict:
    """An episode as its unit's line records it: what it did step by step (the step instructions the policy
    acted on: where a long-horizon episode stopped) and why it ended."""
    return {"scene_seed": e.seed, "steps": e.steps, "success": e.success, "reason": e.reason,
            "wall_time_s": round(e.wall_time_s, 3), "step_instructions": e.step_instructions,
            **({"policy_stats": e.policy_stats} if e.policy_stats else {})}


def unit_row(variation: str, seed: int, records: list[dict]) -> dict:
    """One (seed, variation)'s results line from its episodes' records, in episode order."""
    task, _, var = variation.partition("+")
    successes = sum(r["success"] for r in records)
    return {
        "task": task, "variation": int(var), "variation_id": variation, "level": level_of(variation), "seed": seed,
        "episodes": len(records), "successes": successes, "rate": successes / len(records),
        "episode_records": records,
    }

