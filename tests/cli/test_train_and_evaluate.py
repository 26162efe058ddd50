"""CLAP end to end through the command line, with tiny models trained a few steps: finetune-planner, train-actor
(CLAP's actor and the RVT-2 baseline), then evaluate and rollout with them. Success is not asserted (a few
steps of training); that the pipeline runs, records what it ran on and resumes is."""

import json
import shutil

import imageio.v2 as imageio
import pytest
from typer.testing import CliRunner

from clap_cli.main import app

pytestmark = pytest.mark.xdist_group("test_train_and_evaluate")  # one xdist worker builds the trained runs once

runner = CliRunner()
TASKS = "push_button+0,open_drawer+0"  # the variations of the two_task_dataset fixture (tests/conftest.py)
PLANNER_YAML = """model: tiny
image_size: 56
val_samples: 2
max_new_tokens: 48
view_cache: false
optim: {batch_size: 2, steps: 2, epochs: null, log_every: 1, val_every: 0, device: cpu}
"""
ACTOR_YAML = """view_size: 64
patch_size: 16
channels: 16
width: 32
heads: 2
within_layers: 1
joint_layers: 1
text_length: 48
optim: {batch_size: 2, steps: 2, epochs: null, log_every: 1, val_every: 0, device: cpu}
"""


def invoke(*args):
    result = runner.invoke(app, [str(a) for a in args])
    assert result.exit_code == 0, result.output
    return result


@pytest.fixture(scope="module")
def runs(tmp_path_factory, two_task_dataset):
    root = tmp_path_factory.mktemp("clap-e2e")
    data = two_task_dataset
    (root / "planner.yaml").write_text(PLANNER_YAML)
    (root / "actor.yaml").write_text(ACTOR_YAML)
    invoke("finetune-planner", data, "--config", root / "planner.yaml", "--out", root / "planner")
    invoke("train-actor", data, "--config", root / "actor.yaml", "--out", root / "actor")
    invoke("train-actor", data, "--config", root / "actor.yaml", "--baseline", "rvt2", "--out", root / "rvt2")
    return root


def test_training_commands_write_run_folders(runs, two_task_dataset):
    for name, kind in (("planner", "planner"), ("actor", "actor"), ("rvt2", "rvt2")):
        config = json.loads((runs / name / "config.json").read_text())
        assert config["optim"]["steps"] == 2 and config["job"]["data_dir"] == str(two_task_dataset)
        assert (runs / name / "training_state.pt").exists() and not (runs / name / "model" / "training_state.pt").exists() and (runs / name / "curves.png").exists()
        assert [r["step"] for r in map(json.loads, (runs / name / "metrics.jsonl").read_text().splitlines())
                if "loss" in r] == [1, 2]
    assert json.loads((runs / "rvt2" / "config.json").read_text())["job"]["baseline"] == "rvt2"
    again = runner.invoke(app, ["train-actor", str(two_task_dataset), "--config", str(runs / "actor.yaml"),
                                "--out", str(runs / "actor")])
    assert again.exit_code == 2 and "--resume" in again.output  # a trained run is never silently overwritten


@pytest.mark.parametrize("name, command", [("planner", "finetune-planner"), ("actor", "train-actor")])
def test_resume_with_more_steps_extends_a_finished_run(runs, two_task_dataset, tmp_path, name, command):
    run = tmp_path / name
    shutil.copytree(runs / name, run)  # the fixture's run: `--steps 2` through the config (it stays as it is)
    yaml = runs / f"{name}.yaml"
    refused = runner.invoke(app, [command, str(two_task_dataset), "--config", str(yaml), "--out", str(run),
                                  "--steps", "4", "--lr", "0.5", "--resume"])
    assert refused.exit_code == 2 and "another config" in refused.output  # only the length may change
    invoke(command, two_task_dataset, "--config", yaml, "--out", run, "--steps", 4, "--resume")
    rows = [json.loads(line) for line in (run / "metrics.jsonl").read_text().splitlines()]
    assert [r["step"] for r in rows if "loss" in r] == [1, 2, 3, 4]
    assert json.loads((run / "config.json").read_text())["optim"]["steps"] == 4
    shorter = runner.invoke(app, [command, str(two_task_dataset), "--config", str(yaml), "--out", str(run),
                                  "--steps", "3", "--resume"])
    assert shorter.exit_code == 2 and "at step 4" in shorter.output


@pytest.mark.parametrize("inputs", ["rgb", "rgbd", "rgbd+pos"])
def test_each_actor_inputs_ablation_trains_and_is_recorded(runs, two_task_dataset, tmp_path, inputs):
    from clap_core.actor import Actor

    run = tmp_path / "actor"
    invoke("train-actor", two_task_dataset, "--config", runs / "actor.yaml", "--out", run, "--steps", 1,
           "--actor-inputs", inputs)
    assert json.loads((run / "config.json").read_text())["job"]["inputs"] == inputs
    actor = Actor.from_pretrained(run)
    assert actor.config.inputs == inputs and actor.describe()["inputs"] == inputs
    encoder = actor.fine.encoder
    assert (encoder.dinov2 is not None, encoder.position is not None) == {
        "rgb": (False, False), "rgbd": (True, False), "rgbd+pos": (True, True)}[inputs]
    assert (run / "model" / "dinov2").is_dir() == (inputs != "rgb")


@pytest.mark.parametrize("name, options", [
    ("clap", ["--policy", "clap", "--planner", "{planner}", "--actor", "{actor}"]),
    ("planner-oracle", ["--policy", "clap", "--planner", "oracle", "--actor", "{actor}"]),
    ("actor-oracle", ["--policy", "clap", "--planner", "{planner}", "--actor", "oracle"]),
    ("rvt2", ["--policy", "rvt2", "--checkpoint", "{rvt2}"]),
])
def test_evaluate_runs_records_and_resumes(runs, two_task_dataset, name, options):
    out = runs / "eval" / name
    options = [o.format(planner=runs / "planner", actor=runs / "actor", rvt2=runs / "rvt2") for o in options]
    command = ["evaluate", "--tasks", TASKS, "--seeds", "200", "--episodes", "1", "--max-steps", "2",
               "--image-size", "64", "--out", out, *options]
    invoke(*command)
    rows = [json.loads(line) for line in (out / "results.jsonl").read_text().splitlines()]
    assert sorted(r["variation_id"] for r in rows) == sorted(TASKS.split(","))
    for row in rows:
        record = row["episode_records"][0]
        assert 0 <= record["steps"] <= 2 and isinstance(record["success"], bool)
        assert record["success"] or record["reason"]
        if name in ("clap", "actor-oracle"):
            assert {"planner_retries", "planner_failures"} <= set(record["policy_stats"])
    config = json.loads((out / "config.json").read_text())
    recorded = config["policy_runs"]
    if name == "rvt2":
        assert recorded["checkpoint"]["data_dir"] == str(two_task_dataset)
    else:
        assert recorded["planner"] == "oracle" or recorded["planner"]["plan_levels"] == ["train"]
        assert recorded["actor"] == "oracle" or recorded["actor"]["data_dir"] == str(two_task_dataset)
    # resume: a finished folder runs nothing again; a lost unit is run again, alone
    invoke(*command)
    assert len((out / "results.jsonl").read_text().splitlines()) == 2
    (out / "results.jsonl").write_text(json.dumps(rows[0]) + "\n")
    invoke(*command)
    again = [json.loads(line) for line in (out / "results.jsonl").read_text().splitlines()]
    assert again[0] == rows[0] and len(again) == 2 and again[1]["variation_id"] == rows[1]["variation_id"]


def test_rollout_with_checkpoints_films_the_planner_beside_the_camera(runs):
    video = runs / "rollout.mp4"
    result = invoke("rollout", "--task", "push the maroon button [/]", "--planner", runs / "planner", "--actor",
                    runs / "actor", "--image-size", "64", "--max-steps", "1", "--render", video, "--video-size", "64")
    assert "push the maroon button [/]" in result.output  # the typed words are what the policy was told
    assert "scripted expert" not in result.output
    frames = imageio.mimread(video)
    assert frames[0].shape == (64, 128, 3)  # camera, then the planner's panel
    expert = invoke("rollout", "--task", "push_button+0", "--max-steps", "1")
    assert "running the scripted expert" in expert.output


# probes of issue 16 that need trained runs (the others: tests/reliability/test_probes.py)

def test_a_failed_start_leaves_no_config_that_blocks_the_corrected_command(runs):
    out = runs / "eval" / "wrong-actor"
    base = ["evaluate", "--tasks", "push_button+0", "--seeds", "200", "--episodes", "1", "--max-steps", "1",
            "--out", out, "--policy", "clap", "--planner", "oracle"]
    wrong = runner.invoke(app, [str(a) for a in base + ["--actor", runs / "rvt2"]])  # an RVT2 run, not an actor
    assert wrong.exit_code == 2 and "not Actor" in wrong.stderr, wrong.output
    assert not (out / "config.json").exists()
    invoke(*base, "--actor", runs / "actor")
    assert (out / "config.json").exists()


def test_another_camera_size_than_the_models_were_trained_on_is_refused(runs):
    command = ["evaluate", "--tasks", "push_button+0", "--seeds", "200", "--episodes", "1", "--policy", "rvt2",
               "--checkpoint", runs / "rvt2", "--out", runs / "eval" / "size"]
    result = runner.invoke(app, [str(a) for a in command + ["--image-size", "128"]])
    assert result.exit_code == 2 and "trained on 64 px cameras" in result.stderr and "--image-size 64" in result.stderr
    assert not (runs / "eval" / "size").exists()
    invoke(*command, "--max-steps", "1")  # no --image-size: the trained one
    assert json.loads((runs / "eval" / "size" / "config.json").read_text())["image_size"] == 64


def test_a_damaged_model_file_is_one_error_line(runs, tmp_path):
    import shutil

    damaged = tmp_path / "actor"
    shutil.copytree(runs / "actor", damaged)
    weights = damaged / "model" / "model.safetensors"
    weights.write_bytes(weights.read_bytes()[:1000])
    result = runner.invoke(app, ["rollout", "--task", "push_button+0", "--planner", "oracle", "--actor", str(damaged),
                                 "--max-steps", "1"])
    assert result.exit_code == 1 and "Traceback" not in result.output
    assert result.stderr.startswith(f"error: {weights} is damaged") and len(result.stderr.splitlines()) == 1
