import json

import imageio.v2 as imageio
import pytest

from clap_core.errors import ClapError
from clap_core.evaluation.protocol import EvalConfig, evaluate, read_results
from clap_core.evaluation.summary import summarise, write_summary
from clap_core.policy.base import Policy
from clap_core.provenance import provenance
from clap_core.sim.action import Action


class HoldStill(Policy):
    """Deliberately useless: asks to stay at the current gripper pose, forever."""

    def act(self, observation, instruction, history):
        return Action(observation.gripper_position, observation.gripper_quaternion, observation.gripper_open), "wait"


SMALL = dict(tasks=("push_button+0", "pick_and_lift+2"), seeds=(200, 300), episodes=2, image_size=32)


def test_useless_policy_scores_zero_and_ends_on_the_step_limit(tmp_path):
    total, results = evaluate(tmp_path, EvalConfig(**SMALL, max_steps=3), policy_factory=HoldStill)
    assert total == 8
    outcomes = [r for r, _ in results]
    assert not any(r.success for r in outcomes)
    assert all(r.steps == 3 and r.reason.startswith("step_limit") for r in outcomes)
    summary = write_summary(tmp_path)
    assert summary["levels"]["train"]["mean"] == 0.0 and summary["episodes"] == 8


def test_expert_scores_full_marks_with_seeded_scenes(tmp_path):
    _, results = evaluate(tmp_path, EvalConfig(**SMALL))
    outcomes = [r for r, _ in results]
    assert all(r.success for r in outcomes)
    assert sorted({r.seed for r in outcomes}) == [200000, 200001, 300000, 300001]
    rows = read_results(tmp_path)
    assert len(rows) == 4 and all(row["rate"] == 1.0 and len(row["episode_records"]) == 2 for row in rows)
    # each episode records the steps it acted on: the expert's, in the plan's order
    from clap_core.tasks.registry import make_task
    records = [e for row in rows if row["variation_id"] == "push_button+0" for e in row["episode_records"]]
    assert all(e["step_instructions"] == list(make_task("push_button+0").plan().steps)[:e["steps"]] for e in records)


def test_interrupted_evaluation_resumes_to_the_same_summary(tmp_path):
    whole, cut = tmp_path / "whole", tmp_path / "cut"
    list(evaluate(whole, EvalConfig(**SMALL))[1])
    _, results = evaluate(cut, EvalConfig(**SMALL))
    for _, row in results:
        if row is not None:  # stop as soon as the first (seed, variation) line is on disk
            break
    results.close()
    assert len(read_results(cut)) == 1
    remaining, results = evaluate(cut, EvalConfig(**SMALL))
    assert remaining == 6
    list(results)
    assert write_summary(cut) == write_summary(whole)


def test_other_settings_in_the_same_folder_are_refused(tmp_path):
    list(evaluate(tmp_path, EvalConfig(**SMALL))[1])
    with pytest.raises(ClapError, match="other settings"):
        evaluate(tmp_path, EvalConfig(**(SMALL | {"max_steps": 3})))
    with pytest.raises(ClapError, match="holds 2 episodes"):
        evaluate(tmp_path, EvalConfig(**(SMALL | {"episodes": 1})))


def test_a_finished_folder_extends_to_more_episodes_and_seeds_as_if_run_at_once(tmp_path):
    grown, whole = tmp_path / "grown", tmp_path / "whole"
    list(evaluate(whole, EvalConfig(**(SMALL | {"episodes": 3, "seeds": (200, 300, 400)})))[1])
    list(evaluate(grown, EvalConfig(**(SMALL | {"episodes": 1})))[1])
    remaining, results = evaluate(grown, EvalConfig(**(SMALL | {"episodes": 3})))
    assert remaining == 8  # episodes 1 and 2 of the four units, not episode 0 again
    assert sorted(r.seed for r, _ in results) == [200001, 200001, 200002, 200002, 300001, 300001, 300002, 300002]
    remaining, results = evaluate(grown, EvalConfig(**(SMALL | {"episodes": 3, "seeds": (200, 300, 400)})))
    assert remaining == 6  # seed 400's units only
    list(results)
    assert write_summary(grown) == write_summary(whole)
    last = {(r["variation_id"], r["seed"]): r for r in read_results(grown)}
    assert [e["scene_seed"] for e in last[("push_button+0", 200)]["episode_records"]] == [200000, 200001, 200002]


def test_level_scores_are_means_over_variations_with_std_over_seeds():
    rows = [{"variation_id": v, "level": "train", "seed": s, "rate": r, "episodes": 10, "successes": int(10 * r)}
            for v, s, r in [("a+0", 1, 1.0), ("a+0", 2, 0.5), ("b+0", 1, 0.0), ("b+0", 2, 0.5)]]
    summary = summarise(rows)
    assert summary["variations"]["a+0"]["mean"] == 0.75 and summary["variations"]["a+0"]["std"] == 0.25
    assert summary["levels"]["train"]["mean"] == 0.5
    assert summary["levels"]["train"]["std"] == 0.0  # both seeds average 0.5
    assert summary["average"] is None  # L2-L4 were not run


def test_the_average_is_the_mean_of_the_four_level_means_not_of_the_variations():
    rows = [{"variation_id": v, "level": level, "seed": 200, "rate": r, "episodes": 10, "successes": int(10 * r)}
            for v, level, r in [("a+0", "train", 1.0), ("b+0", "train", 1.0), ("c+0", "train", 1.0),
                                ("d+0", "l2", 0.4), ("e+0", "l3", 0.2), ("f+0", "l4", 0.0)]]
    summary = summarise(rows)
    assert summary["average"] == pytest.approx((1.0 + 0.4 + 0.2 + 0.0) / 4)  # over variations it would be 0.6


def test_cli_evaluate_writes_results_summary_plot_and_videos(tmp_path):
    from typer.testing import CliRunner

    from clap_cli.main import app

    out = tmp_path / "ev"
    result = CliRunner().invoke(app, ["evaluate", "--tasks", "push_button+0", "--seeds", "200", "--episodes", "2",
                                      "--image-size", "32", "--videos", "1", "--out", str(out)])
    assert result.exit_code == 0, result.output
    summary = json.loads((out / "summary.json").read_text())
    assert summary["variations"]["push_button+0"]["mean"] == 1.0
    assert imageio.imread(out / "success.png").ndim == 3
    assert len(list((out / "videos").rglob("*.mp4"))) == 1
    config = json.loads((out / "config.json").read_text())
    assert config["seeds"] == [200] and config["provenance"] == provenance()
    bad = CliRunner().invoke(app, ["evaluate", "--tasks", "push_button+0", "--seeds", "2x"])
    assert bad.exit_code == 2 and "--seeds takes integers" in bad.output  # a usage error


def test_the_device_defaults_to_auto_and_cuda_without_one_is_refused():
    import torch

    assert EvalConfig(**SMALL).device == ("cuda" if torch.cuda.is_available() else "cpu")
    with pytest.raises(ClapError, match="auto, cpu or cuda"):
        EvalConfig(**SMALL, device="gpu")
    if not torch.cuda.is_available():
        with pytest.raises(ClapError, match="no CUDA device"):
            EvalConfig(**SMALL, device="cuda")


def test_the_renderer_is_recorded_and_a_folder_from_before_it_was_ran_tiny(tmp_path):
    one = dict(tasks=("push_button+0",), seeds=(200,), image_size=32)
    list(evaluate(tmp_path, EvalConfig(**one, episodes=1))[1])
    config = json.loads((tmp_path / "config.json").read_text())
    assert config["renderer"] == "tiny"
    (tmp_path / "config.json").write_text(json.dumps(config | {"renderer": "egl"}))
    with pytest.raises(ClapError, match="other settings"):
        evaluate(tmp_path, EvalConfig(**one, episodes=1))
    del config["renderer"]  # as an evaluation wrote it before the renderer was recorded
    (tmp_path / "config.json").write_text(json.dumps(config))
    remaining, results = evaluate(tmp_path, EvalConfig(**one, episodes=2))
    assert remaining == 1 and len(list(results)) == 1


def _run_trained_on(tmp_path, camera_settings: dict):
    """A run folder as training writes it (config.json) whose dataset's meta.json has these camera settings."""
    from clap_core.data.archive import FORMAT_VERSION

    data, run = tmp_path / "data", tmp_path / "run"
    data.mkdir()
    run.mkdir()
    (data / "meta.json").write_text(json.dumps({"format_version": FORMAT_VERSION, "configs": {"episodes": {
        "cameras": ["front", "left_shoulder", "right_shoulder", "wrist"], **camera_settings}}}))
    (run / "config.json").write_text(json.dumps({"kind": "rvt2", "job": {"data_dir": str(data)}}))
    return run


@pytest.mark.parametrize("trained", [{"image_size": 64, "renderer": "tiny"}, {"image_size": 64}],
                         ids=["tiny", "before-the-renderer-was-recorded"])
def test_a_policy_trained_on_tiny_images_is_not_evaluated_with_egl(tmp_path, trained):
    from typer.testing import CliRunner

    from clap_cli.main import app

    run = _run_trained_on(tmp_path, trained)
    assert EvalConfig(tasks=("push_button+0",), policy="rvt2", checkpoint=str(run)).renderer == "tiny"
    out = tmp_path / "ev"
    result = CliRunner().invoke(app, ["evaluate", "--tasks", "push_button+0", "--policy", "rvt2", "--checkpoint",
                                      str(run), "--renderer", "egl", "--out", str(out)])
    assert result.exit_code == 2 and not out.exists()
    assert result.stderr.splitlines() == [f"error: --renderer egl: the --checkpoint run {run} was trained on images of "
                                          f"the tiny renderer ({tmp_path / 'data'}); evaluate it with --renderer tiny "
                                          "(or leave the option out)"]
