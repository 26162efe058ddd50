"""Evaluation throughput under Ray against worker processes, on this machine: the same expert evaluation (the
scripted expert reads the true state, so an episode is physics and motion planning) with `--workers N` and
with `--ray local` on a Ray of N CPUs; episodes/s and the wall time of 1,000 episodes at that rate.

    python bench/bench_ray.py [--cpus 2] [--tasks push_button+0,open_drawer+0] [--seeds 200,300] [--episodes 4]
"""

from __future__ import annotations

import argparse
import tempfile
import time
from pathlib import Path

from threads import pin_threads

pin_threads(1)

import ray  # noqa: E402
from rich.console import Console  # noqa: E402
from rich.table import Table  # noqa: E402

from clap_core.evaluation.protocol import EvalConfig, evaluate  # noqa: E402


def timed(out: Path, config: EvalConfig) -> tuple[int, float, int]:
    start = time.perf_counter()
    total, results = evaluate(out, config)
    successes = sum(result.success for result, _ in results)
    return total, time.perf_counter() - start, successes


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--cpus", type=int, default=2)
    parser.add_argument("--tasks", default="push_button+0,open_drawer+0")
    parser.add_argument("--seeds", default="200,300")
    parser.add_argument("--episodes", type=int, default=4)
    parser.add_argument("--image-size", type=int, default=64)
    args = parser.parse_args()
    common = dict(tasks=tuple(args.tasks.split(",")), seeds=tuple(int(s) for s in args.seeds.split(",")),
                  episodes=args.episodes, image_size=args.image_size)
    rows = []
    with tempfile.TemporaryDirectory() as tmp:
        rows.append(("worker processes", *timed(Path(tmp) / "mp", EvalConfig(**common, workers=args.cpus))))
        start = time.perf_counter()
        ray.init(num_cpus=args.cpus, include_dashboard=False, log_to_driver=False)
        started = time.perf_counter() - start
        rows.append(("ray (local)", *timed(Path(tmp) / "ray", EvalConfig(**common, ray="local"))))
        ray.shutdown()
    table = Table(title=f"expert evaluation, {args.cpus} CPUs: {len(common['tasks'])} variations x "
                        f"{len(common['seeds'])} seeds x {args.episodes} episodes, {args.image_size} px")
    for column in ("backend", "episodes", "wall s", "episodes/s", "h per 1,000 episodes", "successes"):
        table.add_column(column, justify="left" if column == "backend" else "right")
    for name, total, seconds, successes in rows:
        table.add_row(name, str(total), f"{seconds:.1f}", f"{total / seconds:.3f}", f"{1000 / (total / seconds) / 3600:.2f}",
                      str(successes))
    console = Console()
    console.print(table)
    console.print(f"ray.init (a local Ray of {args.cpus} CPUs) took {started:.1f} s, not counted above")


if __name__ == "__main__":
    main()
