"""What GemBench's protocol costs, from evaluation folders: each episode's recorded wall time per level gives the
episodes a minute on W workers and the projected time of the whole benchmark at one seed (92 variations x 10
episodes) and of GemBench's full protocol (92 variations x 5 seeds x 20 episodes), on one machine of W workers
and on a Ray cluster of N such machines (the work splits by (seed, variation) unit, so it scales until the units
run out: 460 of them).

    python bench/protocol_cost.py runs/gembench-cpu/eval/clap runs/gembench-cpu/eval/rvt2 --workers 2 --machines 8

An episode's wall time is measured where it ran: beside other work it is longer than on idle cores (the table
says what the folders' episodes ran beside only if you do: note it with the figures).
"""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np

from clap_core.evaluation.protocol import read_results, select_units
from clap_core.evaluation.summary import GEMBENCH_LEVELS
from clap_core.tasks.levels import LEVELS

ONE_SEED_EPISODES = 10
FULL = {"seeds": 5, "episodes": 20}


def level_seconds(folder: Path) -> dict[str, np.ndarray]:
    """level -> the wall time (s) of every episode the folder holds."""
    times: dict[str, list[float]] = {}
    for row in select_units(read_results(folder), None):
        times.setdefault(row["level"], []).extend(e["wall_time_s"] for e in row["episode_records"])
    return {level: np.array(t) for level, t in times.items()}


def main():
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("folders", nargs="+", type=Path, help="evaluation folders (results.jsonl)")
    parser.add_argument("--workers", type=int, default=2, help="worker processes of one machine")
    parser.add_argument("--machines", type=int, default=8, help="machines of the Ray cluster projected")
    args = parser.parse_args()

    print(f"| policy | level | episodes timed | mean s/episode | episodes/min on {args.workers} workers |")
    print("|---|---|---|---|---|")
    projections = []
    for folder in args.folders:
        seconds = level_seconds(folder)
        for level in GEMBENCH_LEVELS:
            if level in seconds:
                t = seconds[level]
                print(f"| {folder.name} | {level} | {len(t)} | {t.mean():.1f} | {60 * args.workers / t.mean():.1f} |")
        if all(level in seconds for level in GEMBENCH_LEVELS):
            # core-seconds of one episode of every variation, each level at its own mean
            sweep = sum(len(LEVELS[level]) * seconds[level].mean() for level in GEMBENCH_LEVELS)
            projections.append((folder.name, sweep))
    if projections:
        print(f"\n| policy | seed 200 x {ONE_SEED_EPISODES} episodes, {args.workers} workers | full protocol "
              f"(5 seeds x 20), {args.workers} workers | full protocol, {args.machines} machines |")
        print("|---|---|---|---|")
        for name, sweep in projections:
            one_seed = sweep * ONE_SEED_EPISODES / args.workers / 3600
            full = sweep * FULL["seeds"] * FULL["episodes"] / args.workers / 3600
            print(f"| {name} | {one_seed:.1f} h | {full:.1f} h | {full / args.machines:.1f} h |")


if __name__ == "__main__":
    main()
