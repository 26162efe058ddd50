"""Scores from results.jsonl as docs/benchmark.md defines them: a variation's score is the mean over test
seeds of its success rate; a level's score is the unweighted mean over its variations; the standard
deviation is over seeds (of the variation's rate, and of the level's per-seed mean). The average is the
paper's: the mean of the four level means (L1-L4), written only when all four levels were run.

A results folder resumed with other --tasks or --seeds keeps every line it has, but a summary covers the
units of the command that asks for it, each once: what the printed table says is what the command ran."""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np

from ..files import write_json_atomic, writing
from .protocol import read_results, select_units

SUMMARY, PLOT = "summary.json", "success.png"
GEMBENCH_LEVELS = ("train", "l2", "l3", "l4")


def summarise(rows: list[dict]) -> dict:
    by_variation: dict[str, dict[int, float]] = {}
    levels: dict[str, str] = {}
    for r in rows:
        by_variation.setdefault(r["variation_id"], {})[r["seed"]] = r["rate"]
        levels[r["variation_id"]] = r["level"]
    variations = {
        v: {"level": levels[v], "mean": float(np.mean(list(rates.values()))),
            "std": float(np.std(list(rates.values()))), "rates": {str(s): rates[s] for s in sorted(rates)}}
        for v, rates in by_variation.items()
    }
    per_level = {}
    for level in sorted(set(levels.values())):
        members = [v for v in by_variation if levels[v] == level]
        seeds = sorted({s for v in members for s in by_variation[v]})
        per_seed = [np.mean([by_variation[v][s] for v in members if s in by_variation[v]]) for s in seeds]
        per_level[level] = {"mean": float(np.mean([variations[v]["mean"] for v in members])),
                            "std": float(np.std(per_seed)), "variations": len(members)}
    complete = all(level in per_level for level in GEMBENCH_LEVELS)
    average = float(np.mean([per_level[level]["mean"] for level in GEMBENCH_LEVELS])) if complete else None
    return {"variations": variations, "levels": per_level, "average": average,
            "episodes": int(sum(r["episodes"] for r in rows)), "successes": int(sum(r["successes"] for r in rows))}


def write_summary(out_dir: Path, units: list[tuple[str, int]] | None = None) -> dict:
    """summary.json and the success plot next to results.jsonl (both written atomically), over the lines of
    `units` (`protocol.units_of(config)`: the command's own; None: every unit in the file)."""
    out_dir = Path(out_dir)
    summary = summarise(select_units(read_results(out_dir), units))
    write_json_atomic(out_dir / SUMMARY, summary)
    plot_summary(summary, out_dir / PLOT)
    return summary


def plot_summary(summary: dict, path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    variations = summary["variations"]
    names = list(variations)
    level_names = list(summary["levels"])
    colours = {lvl: plt.cm.tab10(i) for i, lvl in enumerate(level_names)}
    fig, (ax_var, ax_lvl) = plt.subplots(1, 2, figsize=(max(8.0, 0.28 * len(names) + 4), 4.5),
                                         gridspec_kw={"width_ratios": [max(len(names), 1), max(len(level_names), 1) + 1]})
    ax_var.bar(range(len(names)), [100 * variations[n]["mean"] for n in names],
               yerr=[100 * variations[n]["std"] for n in names], color=[colours[variations[n]["level"]] for n in names])
    ax_var.set_xticks(range(len(names)), names, rotation=90, fontsize=7)
    ax_var.set_ylabel("success rate (%)")
    ax_var.set_ylim(0, 105)
    ax_var.set_title("per variation (mean ± std over seeds)")
    ax_lvl.bar(level_names, [100 * summary["levels"][lvl]["mean"] for lvl in level_names],
               yerr=[100 * summary["levels"][lvl]["std"] for lvl in level_names],
               color=[colours[lvl] for lvl in level_names])
    ax_lvl.set_ylim(0, 105)
    ax_lvl.set_title("per level")
    fig.tight_layout()
    tmp = path.with_name(f".{path.stem}.tmp.png")
    try:
        with writing(path):
            fig.savefig(tmp, dpi=100)
            os.replace(tmp, path)
    finally:
        plt.close(fig)
        tmp.unlink(missing_ok=True)
