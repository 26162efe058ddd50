"""Intervals for a level's score and for the difference of two policies, and where a failed episode stopped."""

import pytest

from clap_core.evaluation.compare import difference_intervals, level_intervals, where_it_stopped
from clap_core.evaluation.summary import summarise


def _summary(rates_by_level: dict[str, list[float]], episodes: int = 10) -> dict:
    rows = [{"variation_id": f"{level}_{i}+0", "level": level, "seed": 200, "rate": rate, "episodes": episodes,
             "successes": round(rate * episodes)}
            for level, rates in rates_by_level.items() for i, rate in enumerate(rates)]
    return summarise(rows)


LEVELS = {"train": [1.0, 0.9, 0.2, 0.7], "l2": [0.5, 0.1, 0.9], "l3": [0.3, 0.0], "l4": [0.0, 0.1]}


def _episodes(summary, n=10):
    return {v: n for v in summary["variations"]}


def test_level_intervals_hold_the_score_and_the_average_is_the_mean_of_the_level_means():
    summary = _summary(LEVELS)
    table = level_intervals({"clap": summary}, {"clap": _episodes(summary)}, draws=2000)["clap"]
    for level, rates in LEVELS.items():
        assert table[level]["low"] <= sum(rates) / len(rates) == pytest.approx(table[level]["mean"])
        assert table[level]["mean"] <= table[level]["high"]
    assert table["average"]["mean"] == pytest.approx(summary["average"])
    certain = _summary({"train": [1.0, 1.0], "l2": [0.0], "l3": [0.0], "l4": [0.0]})
    exact = level_intervals({"p": certain}, {"p": _episodes(certain)}, draws=500)["p"]["train"]
    assert exact["low"] == exact["high"] == 1.0  # every episode of every variation succeeded: nothing to resample


def test_more_episodes_narrow_the_interval():
    summary = _summary({"train": [0.5, 0.5, 0.5]})
    widths = [level_intervals({"p": summary}, {"p": _episodes(summary, n)}, draws=4000)["p"]["train"]
              for n in (10, 1000)]
    assert widths[1]["high"] - widths[1]["low"] < (widths[0]["high"] - widths[0]["low"]) / 3


def test_a_paired_difference_sees_a_constant_gap_that_the_spread_of_variations_would_hide():
    spread = [0.95, 0.15, 0.75, 0.35, 0.55, 0.25, 0.85, 0.45]
    a, b = _summary({"train": spread}, 1000), _summary({"train": [r - 0.1 for r in spread]}, 1000)
    diff = difference_intervals(a, b, _episodes(a, 1000), _episodes(b, 1000), draws=4000)["train"]
    assert diff["mean"] == pytest.approx(0.1) and 0.05 < diff["low"] < diff["high"] < 0.15
    same = difference_intervals(a, a, _episodes(a, 1000), _episodes(a, 1000), draws=1000)["train"]
    assert same["low"] <= 0 <= same["high"]


PLAN = ["open the drawer", "pick up the cup", "put the cup in the drawer"]


def test_a_failed_episode_is_read_against_the_plan():
    acted = {"success": False, "reason": "step_limit: 25 actions without success"}
    actor = where_it_stopped(acted | {"step_instructions": PLAN[:2]}, PLAN)
    assert actor == {"part": "actor", "plan_step": 1, "plan_steps": 3, "reason": acted["reason"]}
    skipped = where_it_stopped(acted | {"step_instructions": ["Open the  drawer", "put the cup in the drawer"]}, PLAN)
    assert skipped["part"] == "sub-task tracking" and skipped["plan_step"] == 1  # case and spaces do not count
    failed = {"success": False, "reason": "planner_failure: no keypoint", "step_instructions": PLAN[:1]}
    assert where_it_stopped(failed, PLAN)["part"] == "planning" and where_it_stopped(failed, PLAN)["plan_step"] == 1
