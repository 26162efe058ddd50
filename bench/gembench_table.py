"""The table the paper would print, from `clap evaluate` folders: per level L1-L4 and the paper's average (mean of
the four level means) for each policy with a 95% bootstrap interval, beside the paper's Table 4 low-data row
(CLAP, 10 demonstrations per variation) and Table 1's RVT-2; CLAP minus RVT-2 with a paired bootstrap over
variations; per-variation rates; and, for L3 and L4, which half fails and where in its plan an episode stops.

    python bench/gembench_table.py bench/results/gembench_cpu/2026-12-25/eval --out .../table.md

EVAL_DIR holds one folder per policy (clap, rvt2, planner-oracle, actor-oracle); missing ones are left out.
"""

from __future__ import annotations

import argparse
import json
from collections import Counter
from pathlib import Path

from clap_core.evaluation.compare import (difference_intervals, episodes_per_variation, level_intervals,
                                          where_it_stopped)
from clap_core.evaluation.protocol import read_results, select_units
from clap_core.evaluation.summary import GEMBENCH_LEVELS
from clap_core.tasks.registry import make_task

POLICIES = ("clap", "rvt2", "planner-oracle", "actor-oracle")
COLUMNS = (*GEMBENCH_LEVELS, "average")
# the paper's figures (success %, L1 L2 L3 L4 average)
PAPER = {"CLAP, paper Table 4 (10 demos per variation)": (84.5, 81.5, 43.3, 30.5, 60.0),
         "RVT-2, paper Table 1": (89.1, 51.0, 36.0, 0.0, 44.0)}
NAMES = {"clap": "CLAP (here)", "rvt2": "RVT-2 (here)", "planner-oracle": "CLAP, --planner oracle (actor alone)",
         "actor-oracle": "CLAP, --actor oracle (planner alone)"}


def cell(row: dict | None) -> str:
    return "-" if row is None else f"{100 * row['mean']:.1f} [{100 * row['low']:.1f}, {100 * row['high']:.1f}]"


def main():
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("eval_dir", type=Path)
    parser.add_argument("--out", type=Path, default=None, help="also write the tables to this markdown file")
    args = parser.parse_args()

    summaries, rows = {}, {}
    for policy in POLICIES:
        folder = args.eval_dir / policy
        if (folder / "summary.json").exists():
            summaries[policy] = json.loads((folder / "summary.json").read_text())
            rows[policy] = select_units(read_results(folder), None)
    episodes = {p: episodes_per_variation(r) for p, r in rows.items()}
    lines = ["| policy | variations | L1 | L2 | L3 | L4 | average |", "|---|---|---|---|---|---|---|"]
    intervals = level_intervals(summaries, episodes)
    for policy, levels in intervals.items():
        count = "/".join(str(summaries[policy]["levels"].get(lv, {}).get("variations", 0)) for lv in GEMBENCH_LEVELS)
        lines.append(f"| {NAMES[policy]} | {count} | " + " | ".join(cell(levels.get(c)) for c in COLUMNS) + " |")
    for name, figures in PAPER.items():
        lines.append(f"| {name} | 31/28/21/12 | " + " | ".join(f"{f:.1f}" for f in figures) + " |")
    lines.append("")
    lines.append("Each cell: success % [95% interval, bootstrap over variations and their episodes].")
    if {"clap", "rvt2"} <= set(summaries):
        diff = difference_intervals(summaries["clap"], summaries["rvt2"], episodes["clap"], episodes["rvt2"])
        lines += ["", "| CLAP minus RVT-2 | " + " | ".join(("L1", "L2", "L3", "L4", "average")) + " |",
                  "|---|---|---|---|---|---|", "| points | " + " | ".join(cell(diff.get(c)) for c in COLUMNS) + " |"]
    lines += ["", "## Per variation (success %)", "",
              "| variation | level | " + " | ".join(NAMES[p] for p in summaries) + " |",
              "|---|---|" + "---|" * len(summaries)]
    variations = list(next(iter(summaries.values()))["variations"]) if summaries else []
    for v in variations:
        level = summaries[next(iter(summaries))]["variations"][v]["level"]
        rates = [summaries[p]["variations"].get(v) for p in summaries]
        lines.append(f"| {v} | {level} | " + " | ".join("-" if r is None else f"{100 * r['mean']:.0f}" for r in rates)
                     + " |")
    lines += failure_analysis(summaries, rows)
    text = "\n".join(lines)
    print(text)
    if args.out is not None:
        args.out.write_text(text + "\n")


def failure_analysis(summaries: dict, rows: dict) -> list[str]:
    """For L3 and L4: the four policies' level scores side by side (which half fails), then for CLAP's and the
    planner-alone's failed episodes, the part that failed and the plan step they stopped at."""
    lines = ["", "## Where L3 and L4 fail", ""]
    for level in ("l3", "l4"):
        scores = {p: s["levels"].get(level, {}).get("mean") for p, s in summaries.items()}
        lines.append(f"**{level.upper()}**: " + ", ".join(f"{NAMES[p]} {100 * m:.1f}" for p, m in scores.items()
                                                           if m is not None))
        for policy in ("clap", "actor-oracle"):
            if policy not in rows:
                continue
            parts, stops = Counter(), Counter()
            for row in rows[policy]:
                if row["level"] != level:
                    continue
                plan = list(make_task(row["variation_id"]).plan().steps)
                for record in row["episode_records"]:
                    if not record["success"]:
                        where = where_it_stopped(record, plan)
                        parts[where["part"]] += 1
                        stops[f"{where['plan_step'] + 1}/{where['plan_steps']}"] += 1
            if parts:
                lines.append(f"- {NAMES[policy]}, failed episodes by part: "
                             + ", ".join(f"{k} {n}" for k, n in parts.most_common())
                             + "; stopped at plan step (1-based / steps): "
                             + ", ".join(f"{k}: {n}" for k, n in sorted(stops.items(), key=lambda kv: -kv[1])[:12]))
        lines.append("")
    return lines


if __name__ == "__main__":
    main()
