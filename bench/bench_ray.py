"""Evaluation throughput under Ray against worker processes, on this machine: the same evaluation with
`--workers N` and with `--ray local` on a Ray of N CPUs; for a learned policy also on Ray with one model server
(the models loaded once, the tasks' forwards sent to it) against every task loading its own (`--model-servers 0`).
Prints episodes/min and the wall time of 1,000 episodes at that rate.

    python bench/bench_ray.py [--cpus 2] [--tasks push_button+0,open_drawer+0] [--seeds 200,300] [--episodes 4]
    python bench/bench_ray.py --policy rvt2 --checkpoint runs/rvt2 [--max-steps 5]
    python bench/bench_ray.py --policy clap --planner runs/planner --actor runs/actor

The expert reads the true state, so its episode is physics and motion planning; a learned policy's adds the
cameras, fusion and the models' forwards.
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

from clap_core.evaluation.protocol import SERVED, EvalConfig, evaluate  # noqa: E402
from clap_core.files import read_jsonl  # noqa: E402


def timed(out: Path, config: EvalConfig) -> tuple[int, float, int, str]:
    start = time.perf_counter()
    total, results = evaluate(out, config)
    successes = sum(result.success for result, _ in results)
    served = read_jsonl(out / SERVED) if (out / SERVED).exists() else []
    batches = (f"{served[0]['stage_requests']} requests in {served[0]['batches']} forwards "
               f"(largest {served[0]['largest_batch']}), {served[0]['answers']} planner answers") if served else ""
    return total, time.perf_counter() - start, successes, batches


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--cpus", type=int, default=2)
    parser.add_argument("--tasks", default="push_button+0,open_drawer+0")
    parser.add_argument("--seeds", default="200,300")
    parser.add_argument("--episodes", type=int, default=4)
    parser.add_argument("--max-steps", type=int, default=25)
    parser.add_argument("--image-size", type=int, default=64)
    parser.add_argument("--policy", default="expert")
    parser.add_argument("--planner")
    parser.add_argument("--actor")
    parser.add_argument("--checkpoint")
    args = parser.parse_args()
    common = dict(tasks=tuple(args.tasks.split(",")), seeds=tuple(int(s) for s in args.seeds.split(",")),
                  episodes=args.episodes, max_steps=args.max_steps, image_size=args.image_size, policy=args.policy,
                  planner=args.planner, actor=args.actor, checkpoint=args.checkpoint)
    learned = args.policy != "expert"
    rows = []
    with tempfile.TemporaryDirectory() as tmp:
        rows.append(("worker processes", *timed(Path(tmp) / "mp", EvalConfig(**common, workers=args.cpus))))
        start = time.perf_counter()
        ray.init(num_cpus=args.cpus, include_dashboard=False, log_to_driver=False)
        started = time.perf_counter() - start
        if learned:
            rows.append(("ray, a model per task", *timed(Path(tmp) / "ray", EvalConfig(**common, ray="local",
                                                                                       model_servers=0))))
            rows.append(("ray, 1 model server", *timed(Path(tmp) / "served", EvalConfig(**common, ray="local",
                                                                                        model_servers=1))))
        else:
            rows.append(("ray (local)", *timed(Path(tmp) / "ray", EvalConfig(**common, ray="local"))))
        ray.shutdown()
    table = Table(title=f"{args.policy} evaluation, {args.cpus} CPUs: {len(common['tasks'])} variations x "
                        f"{len(common['seeds'])} seeds x {args.episodes} episodes (at most {args.max_steps} actions), "
                        f"{args.image_size} px")
    for column in ("backend", "episodes", "wall s", "episodes/min", "h per 1,000 episodes", "successes", "server"):
        table.add_column(column, justify="left" if column in ("backend", "server") else "right")
    for name, total, seconds, successes, batches in rows:
        table.add_row(name, str(total), f"{seconds:.1f}", f"{60 * total / seconds:.2f}",
                      f"{1000 / (total / seconds) / 3600:.2f}", str(successes), batches)
    console = Console(width=160)
    console.print(table)
    console.print(f"ray.init (a local Ray of {args.cpus} CPUs) took {started:.1f} s, not counted above")


if __name__ == "__main__":
    main()
