"""Reading evaluation folders against each other: 95% intervals of a level's score and of the difference of two
policies, by a bootstrap over variations, and where long-horizon episodes stop in their plans.

A level's score is the unweighted mean over its variations (summary.py); its uncertainty has two sources, which
variations the level holds and which episodes each ran. The bootstrap resamples both: variations with
replacement, then each variation's episodes (a binomial draw at its observed rate). A difference of two policies
resamples the same variations for both (they ran the same scenes), so the variation-to-variation spread that
both share cancels.
"""

from __future__ import annotations

import re

import numpy as np

from .summary import GEMBENCH_LEVELS

BOOTSTRAP_DRAWS = 10_000


def _resampled_level_means(rates: np.ndarray, episodes: np.ndarray, picks: np.ndarray,
                           rng: np.random.Generator) -> np.ndarray:
    """Per draw, the mean over the picked variations of a binomial redraw of their rates: (draws,)."""
    chosen_rates, chosen_episodes = rates[picks], episodes[picks]
    return (rng.binomial(chosen_episodes, chosen_rates) / chosen_episodes).mean(axis=1)


def _variations_of(summary: dict, level: str, among: dict | None = None) -> list[str]:
    return [v for v, row in summary["variations"].items() if row["level"] == level and (among is None or v in among)]


def _resampled(summary: dict, episodes: dict[str, int], names: list[str], picks: np.ndarray,
               rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray]:
    """The variations' observed rates and the level mean's bootstrap sample over `picks`."""
    rates = np.array([summary["variations"][v]["mean"] for v in names])
    return rates, _resampled_level_means(rates, np.array([episodes[v] for v in names]), picks, rng)


def _with_average(rows: dict, samples: dict, observed: float | None) -> dict:
    """The paper's average (mean of the four level means) beside the levels, where all four ran."""
    if all(level in samples for level in GEMBENCH_LEVELS):
        if observed is None:
            observed = float(np.mean([rows[level]["mean"] for level in GEMBENCH_LEVELS]))
        rows["average"] = _interval(observed, np.mean([samples[level] for level in GEMBENCH_LEVELS], axis=0))
    return rows


def level_intervals(summaries: dict[str, dict], episodes: dict[str, dict[str, int]], seed: int = 0,
                    draws: int = BOOTSTRAP_DRAWS) -> dict[str, dict]:
    """policy -> level -> {mean, low, high}: each level's score with its 95% bootstrap interval, and the
    paper's average (mean of the four level means) where all four levels ran. `summaries`: policy ->
    summary.json; `episodes`: policy -> variation -> episodes run."""
    rng = np.random.default_rng(seed)
    table: dict[str, dict] = {}
    for policy, summary in summaries.items():
        rows, samples = {}, {}
        for level in summary["levels"]:
            names = _variations_of(summary, level)
            picks = rng.integers(len(names), size=(draws, len(names)))
            rates, samples[level] = _resampled(summary, episodes[policy], names, picks, rng)
            rows[level] = _interval(rates.mean(), samples[level])
        table[policy] = _with_average(rows, samples, summary["average"])
    return table


def difference_intervals(first: dict, second: dict, episodes_first: dict[str, int], episodes_second: dict[str, int],
                         seed: int = 0, draws: int = BOOTSTRAP_DRAWS) -> dict[str, dict]:
    """level -> {mean, low, high} of `first` minus `second` (two summary.json over the same variations), the
    variations resampled together; "average" too where all four levels ran."""
    rng = np.random.default_rng(seed)
    rows, samples = {}, {}
    for level in first["levels"]:
        names = _variations_of(first, level, among=second["variations"])
        if not names:
            continue
        picks = rng.integers(len(names), size=(draws, len(names)))
        rates_a, a = _resampled(first, episodes_first, names, picks, rng)
        rates_b, b = _resampled(second, episodes_second, names, picks, rng)
        samples[level] = a - b
        rows[level] = _interval(float(np.mean(rates_a - rates_b)), a - b)
    return _with_average(rows, samples, None)


def _interval(mean: float, sample: np.ndarray) -> dict:
    low, high = np.percentile(sample, [2.5, 97.5])
    return {"mean": float(mean), "low": float(low), "high": float(high)}


def episodes_per_variation(rows: list[dict]) -> dict[str, int]:
    """variation -> episodes its results lines hold (summed over seeds)."""
    counts: dict[str, int] = {}
    for row in rows:
        counts[row["variation_id"]] = counts.get(row["variation_id"], 0) + row["episodes"]
    return counts


def _normalised(step: str) -> str:
    return re.sub(r"\s+", " ", step.strip().lower())


def where_it_stopped(record: dict, plan: list[str]) -> dict:
    """A failed episode's record read against the expert's plan: the plan step it stopped at and which part
    failed there. "planning": the planner gave no usable answer; "sub-task tracking": the policy acted on
    another step than the plan's next one (a step skipped, repeated or invented); "actor": every step so far
    was the plan's, and the action of the last one failed (a motion, the step limit or the task's check)."""
    steps = [_normalised(s) for s in record.get("step_instructions", [])]
    expected = [_normalised(s) for s in plan]
    diverged = next((i for i, step in enumerate(steps) if i >= len(expected) or step != expected[i]), None)
    if record["reason"].startswith("planner_failure"):
        part, at = "planning", len(steps) if diverged is None else diverged
    elif diverged is not None:
        part, at = "sub-task tracking", diverged
    else:
        part, at = "actor", max(len(steps) - 1, 0)
    return {"part": part, "plan_step": at, "plan_steps": len(plan), "reason": record["reason"]}
