"""Simulator and collection speed: physics step, rendering per camera, expert episodes with the share of
rendering / planning / physics in their wall time, collect throughput with 1 and 2 workers.

    python bench/bench_sim.py [--image-size 256] [--episodes 3] [--tasks push_button+0,open_drawer+0]
"""

from __future__ import annotations

import argparse
import shutil
import tempfile
import time
from contextlib import contextmanager
from pathlib import Path

from rich.console import Console
from rich.table import Table

from clap_core.data.collect import CollectConfig, collect
from clap_core.data.recording import RecordingConfig, record_expert_episode
from clap_core.sim.cameras import CAMERA_NAMES, CameraConfig, Cameras
from clap_core.sim.motion import MotionPlanner
from clap_core.sim.world import World
from clap_core.tasks.env import EnvConfig, TaskEnv

DEFAULT_TASKS = "push_button+0,pick_and_lift+0,open_drawer+0,stack_blocks+30,close_jar+15"


@contextmanager
def stopwatch(owner, method: str, totals: dict, label: str | None = None):
    """Accumulate the wall time spent in `owner.method` into totals[label], its calls into totals[label + " calls"]
    (label: the method's name unless given, so that several methods can add to one part)."""
    original = getattr(owner, method)
    label = label or method

    def wrapped(*args, **kwargs):
        start = time.perf_counter()
        try:
            return original(*args, **kwargs)
        finally:
            totals[label] = totals.get(label, 0.0) + time.perf_counter() - start
            totals[f"{label} calls"] = totals.get(f"{label} calls", 0) + 1

    setattr(owner, method, wrapped)
    try:
        yield
    finally:
        setattr(owner, method, original)


def per_call(fn, repeat: int) -> float:
    start = time.perf_counter()
    for _ in range(repeat):
        fn()
    return (time.perf_counter() - start) / repeat


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--image-size", type=int, default=256)
    parser.add_argument("--episodes", type=int, default=3, help="episodes per task in each collect run")
    parser.add_argument("--tasks", default=DEFAULT_TASKS)
    args = parser.parse_args()
    tasks = args.tasks.split(",")
    env_config = EnvConfig(cameras=CameraConfig(args.image_size))
    table = Table(title=f"clap simulator benchmark, {args.image_size}x{args.image_size} images")
    for column in ("measure", "value", "rendering", "planning", "physics"):
        table.add_column(column, justify="right" if column != "measure" else "left")

    env = TaskEnv(tasks[0], env_config)
    env.reset(0)
    step_s = per_call(env.world.step, 500)
    table.add_row("physics step", f"{step_s * 1e3:.3f} ms")
    for name in CAMERA_NAMES:
        table.add_row(f"render {name}", f"{per_call(lambda: env.cameras.render(name), 5) * 1e3:.1f} ms")
    env.close()

    for task in tasks:
        env = TaskEnv(task, env_config)
        totals, physics_steps, keyframes = {}, 0, 0
        original_step = World.step

        def counted_step(world, n=1):
            nonlocal physics_steps
            physics_steps += n
            original_step(world, n)

        start = time.perf_counter()
        with stopwatch(Cameras, "render", totals), stopwatch(MotionPlanner, "plan", totals):
            World.step = counted_step
            try:
                for seed in range(2):
                    episode, _ = record_expert_episode(env, seed, RecordingConfig())
                    keyframes += len(episode.keyframes) if episode else 0
            finally:
                World.step = original_step
        wall = time.perf_counter() - start
        physics = physics_steps * step_s
        table.add_row(f"{task}: expert episode", f"{wall / 2:.2f} s", f"{totals.get('render', 0) / wall:.0%}",
                      f"{totals.get('plan', 0) / wall:.0%}", f"{physics / wall:.0%}")
        table.add_row(f"{task}: per keyframe", f"{wall / max(keyframes, 1) * 1e3:.0f} ms")
        env.close()

    for workers in (1, 2):
        root = Path(tempfile.mkdtemp(prefix="clap-bench-"))
        config = CollectConfig(tasks=tuple(tasks), episodes_per_variation=args.episodes, workers=workers,
                               image_size=args.image_size, seed=100)
        start = time.perf_counter()
        _, outcomes = collect(root, config)
        done = sum(1 for _ in outcomes)
        table.add_row(f"collect, {workers} worker(s)", f"{done / (time.perf_counter() - start) * 60:.1f} episodes/min")
        shutil.rmtree(root)
    Console(width=120).print(table)


if __name__ == "__main__":
    main()
