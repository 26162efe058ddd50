import os
from pathlib import Path

import imageio.v2 as imageio
import pytest
from typer.testing import CliRunner

from clap_cli.main import app
from clap_core.config import resolve_config
from clap_core.data.collect import CollectConfig
from clap_core.data.dataset import Dataset
from clap_core.evaluation.protocol import EvalConfig

runner = CliRunner()


def test_help_lists_every_subcommand():
    result = runner.invoke(app, ["--help"])
    assert result.exit_code == 0
    for name in ("tasks", "collect", "export", "finetune-planner", "train-actor", "evaluate", "rollout"):
        assert name in result.output


def test_tasks_lists_the_training_level():
    result = runner.invoke(app, ["tasks", "--level", "train"], terminal_width=200)
    assert result.exit_code == 0
    assert "(train: 31)" in result.output and "put_money_in_safe+1" in result.output


@pytest.mark.parametrize("form", ["3", "l3", "L3"])
def test_tasks_takes_every_form_of_a_level(form):
    result = runner.invoke(app, ["tasks", "--level", form], terminal_width=200)
    assert result.exit_code == 0, result.output
    assert "(l3: " in result.output


def tree(root: Path) -> set[str]:
    return {str(p.relative_to(root)) for p in root.rglob("*")}


# Each row: a bad invocation, its exit code, and a piece of its one-line message. {tmp} is a scratch folder
# (the working directory), {file} a plain file in it, {yaml_*} config files in it.
BAD_INVOCATIONS = [
    (["rollout", "--task", "push_button+0", "--seed", "-5"], 2, "--seed must be >= 0"),
    (["train-actor", "{tmp}", "--seed", "-1", "--out", "{tmp}/run"], 2, "Invalid value for '--seed'"),
    (["finetune-planner", "{tmp}", "--seed", "-1", "--out", "{tmp}/run"], 2, "Invalid value for '--seed'"),
    (["collect", "{tmp}/ds", "--tasks", "push_button+4", "--seed", "-3"], 2, "seed must be >= 0"),
    (["evaluate", "--tasks", "push_button+0", "--seeds", "-200"], 2, "--seeds must be >= 0"),
    (["collect", "/proc/x", "--tasks", "push_button+4"], 2, "dataset folder /proc/x cannot be written"),
    (["collect", "{file}/ds", "--tasks", "push_button+4"], 2, "not a folder"),
    (["collect", "{file}", "--tasks", "push_button+4"], 2, "exists and is not a folder"),
    (["evaluate", "--tasks", "push_button+0", "--out", "/proc/x"], 2, "results folder /proc/x cannot be written"),
    (["evaluate", "--tasks", "push_button+0", "--out", "{file}/out"], 2, "not a folder"),
    (["rollout", "--task", "push_button+0", "--render", "/proc/x/v.mp4"], 2, "--render folder /proc/x cannot"),
    (["rollout", "--task", "push_button+0", "--render", "{file}/v.mp4"], 2, "not a folder"),
    (["rollout", "--task", "push_button+0", "--render", "{tmp}/v.txt"], 2, "a video file name ends in .mp4"),
    (["rollout", "--task", "push_button+0", "--render", "{tmp}/video"], 2, "a video file name ends in .mp4"),
    (["rollout", "--task", "push_button+0", "--save-clouds", "{file}"], 2, "exists and is not a folder"),
    (["rollout", "--task", "push_button+0", "--save-clouds", "{tmp}"], 2, "is not empty"),
    (["collect", "{tmp}/ds", "--tasks", ""], 2, "--tasks names no variation"),
    (["collect", "{tmp}/ds", "--tasks", " , "], 2, "--tasks names no variation"),
    (["evaluate", "--tasks", ""], 2, "--tasks names no variation"),
    (["collect", "{tmp}/ds", "--tasks", "push_button+4", "--level", "train"], 2, "--tasks and --level are exclusive"),
    (["evaluate", "--tasks", "push_button+0", "--level", "3"], 2, "--tasks and --level are exclusive"),
    (["evaluate", "--tasks", "push_button+0", "--seeds", ""], 2, "--seeds takes integers"),
    (["evaluate", "--tasks", "push_button+0", "--seeds", "200,200"], 2, "--seeds lists 200 more than once"),
    (["evaluate", "--tasks", "push_button+0", "--seeds", "200,,300"], 2, "--seeds takes integers"),
    (["evaluate", "--tasks", "push_button+0", "--seeds", "two"], 2, "--seeds takes integers"),
    (["tasks", "--level", "5"], 2, "unknown level '5'; a level is 1..4, l1..l4 or train"),
    (["collect", "{tmp}/ds", "--level", "l0"], 2, "unknown level 'l0'"),
    (["evaluate", "--level", "test"], 2, "unknown level 'test'"),
    (["collect", "{tmp}/ds", "--tasks", "push_button+4", "--workers", "0"], 2, "workers must be an integer >= 1"),
    (["collect", "{tmp}/ds", "--tasks", "push_button+4", "--episodes-per-variation", "0"], 2,
     "episodes_per_variation must be an integer >= 1"),
    (["collect", "{tmp}/ds", "--tasks", "push_button+4", "--image-size", "8"], 2, "image_size must be an integer >= 16"),
    (["collect", "{tmp}/ds", "--config", "{tmp}/missing.yaml"], 2, "does not exist"),
    (["collect", "{tmp}/ds", "--config", "{yaml_unknown}"], 2, "unknown config field(s) bogus"),
    (["collect", "{tmp}/ds", "--config", "{yaml_seed}"], 2, "seed must be >= 0"),
    (["collect", "{tmp}/ds", "--config", "{yaml_broken}"], 2, "is not valid YAML"),
    (["evaluate", "--tasks", "push_button+0", "--policy", "oracle"], 2, "unknown policy 'oracle'"),
    (["evaluate", "--tasks", "push_button+0", "--episodes", "0"], 2, "episodes must be an integer >= 1"),
    (["rollout", "--task", "opne drawer"], 2, "did you mean"),
    (["rollout", "--task", "push_button+0", "--camera", "ceiling"], 2, "unknown camera 'ceiling'"),
    (["rollout", "--task", "push_button+0", "--policy", "oracle"], 2, "unknown policy 'oracle'"),
    (["rollout", "--task", "push_button+0", "--fps", "0", "--render", "{tmp}/v.mp4"], 2, "Invalid value for '--fps'"),
    (["rollout", "--task", "push_button+0", "--seed", "x"], 2, "Invalid value for '--seed'"),
    (["rollout"], 2, "Missing option '--task'"),
    (["collect", "{tmp}/ds", "--bogus"], 2, "No such option: --bogus"),
    (["evaluate", "--tasks", "push_button+0", "--ray", "local", "--workers", "2"], 2, "--ray and --workers are exclusive"),
    (["collect", "{tmp}/ds", "--tasks", "push_button+4", "--ray", "local", "--workers", "2"], 2,
     "--ray and --workers are exclusive"),
    (["export", "{tmp}/missing", "{tmp}/out"], 2, "dataset folder"),
    (["export", "{tmp}", "{tmp}/out", "--format", "rlds"], 2, "unknown export format 'rlds'"),
    (["collect", "{tmp}/ds", "--tasks", "push_button+4", "--renderer", "opengl"], 2, "unknown renderer 'opengl'"),
    (["evaluate", "--tasks", "push_button+0", "--renderer", "opengl"], 2, "unknown renderer 'opengl'"),
    (["rollout", "--task", "push_button+0", "--renderer", "opengl"], 2, "unknown renderer 'opengl'"),
]


@pytest.mark.parametrize("args, code, message", BAD_INVOCATIONS, ids=[" ".join(a) for a, _, _ in BAD_INVOCATIONS])
def test_bad_invocation_is_one_line_and_writes_nothing(tmp_path, monkeypatch, args, code, message):
    monkeypatch.chdir(tmp_path)  # evaluate's default results folder is relative
    files = {"file": "not a folder\n", "yaml_unknown": "bogus: 3\n", "yaml_seed": "seed: -1\n",
             "yaml_broken": "seed: [1,\n  level: {\n"}
    paths = {name: tmp_path / (name + (".yaml" if name.startswith("yaml") else "")) for name in files}
    for name, text in files.items():
        paths[name].write_text(text)
    before = tree(tmp_path)
    args = [a.format(tmp=tmp_path, **paths) for a in args]
    result = runner.invoke(app, args, terminal_width=60)
    assert result.exit_code == code, result.output
    assert result.stdout == ""
    lines = result.stderr.splitlines()
    assert len(lines) == 1 and lines[0].startswith("error: ") and message in lines[0], result.stderr
    assert "Traceback" not in result.output
    assert tree(tmp_path) == before
    assert not os.path.exists("/proc/x")


@pytest.mark.parametrize("command", ["collect {tmp}/ds --tasks push_button+4", "evaluate --tasks push_button+0",
                                     "rollout --task push_button+0"])
def test_an_egl_renderer_that_does_not_load_is_one_line_and_writes_nothing(tmp_path, monkeypatch, command):
    from clap_core.sim import world

    monkeypatch.setattr(world.pb, "loadPlugin", lambda *args, **kwargs: -1)  # as where no EGL library or driver is
    test_bad_invocation_is_one_line_and_writes_nothing(tmp_path, monkeypatch, command.split() + ["--renderer", "egl"],
                                                       2, "the egl renderer does not load here")


def test_rollout_expert_writes_video(tmp_path):
    video = tmp_path / "out.mp4"
    result = runner.invoke(app, ["rollout", "--task", "push the maroon button", "--seed", "3", "--render", str(video),
                                 "--video-size", "64", "--fps", "10"])
    assert result.exit_code == 0, result.output
    assert "success" in result.output and "maroon" in result.output
    frames = imageio.mimread(video)
    assert len(frames) > 5 and frames[0].shape == (64, 64, 3)
    assert any((f != frames[0]).any() for f in frames[1:])  # sampled during motion, the arm moves


def test_collect_command_and_resume_rerecords_damaged_episodes(tmp_path):
    out = tmp_path / "ds"
    command = ["collect", str(out), "--tasks", "push_button+4", "--episodes-per-variation", "3", "--image-size", "32",
               "--followup-observations", "1"]
    result = runner.invoke(app, command)
    assert result.exit_code == 0, result.output
    # not a terminal (a log file, a pipe): the plain progress line, not a bar drawn for a terminal
    assert result.stdout.splitlines()[0].startswith("collect 3/3 kept 3 failed 0, ") and "━" not in result.stdout
    dataset = Dataset(out)
    assert len(dataset) == 3
    truncated, garbled, intact = (out / row["file"] for row in dataset.index())
    truncated.write_bytes(truncated.read_bytes()[:-100])  # as by a full disk or a killed copy
    garbled.write_bytes(bytes(garbled.stat().st_size))  # the right size, no archive
    intact_time = intact.stat().st_mtime_ns
    result = runner.invoke(app, command)
    assert result.exit_code == 0, result.output
    report = [line for line in result.stdout.splitlines() if line.startswith("damaged ")]
    assert len(report) == 2 and all("recording it again" in line for line in report)
    assert str(truncated.relative_to(out)) in report[0] and "written with" in report[0]
    assert str(garbled.relative_to(out)) in report[1] and "corrupt or truncated" in report[1]
    assert "2 new episodes kept" in result.stdout
    assert sorted(r["seed"] for r in dataset.index()) == [0, 1, 2]
    assert all(dataset.damage(row) is None for row in dataset.index())
    assert intact.stat().st_mtime_ns == intact_time  # the intact episode was not recorded again
    assert len(list(dataset.episodes())) == 3


@pytest.mark.parametrize("form, level", [("3", "l3"), (3, "l3"), ("L2", "l2"), ("l4", "l4"), ("1", "l1"), ("train", "train")])
def test_configs_take_every_form_of_a_level(form, level):
    """`clap evaluate --level 3` (the design card's form), `level: 3` in a YAML file, and `collect --level 1`."""
    assert resolve_config(EvalConfig, None, level=form).level == level
    assert CollectConfig(level=form).level == level
    assert CollectConfig().level == EvalConfig().level == "train"
    assert CollectConfig(tasks=("push_button+0",)).level is None  # the tasks say what runs


@pytest.mark.parametrize("args", [["evaluate", "--tasks", "push_button+0", "--episodes", "1000000000"],
                                  ["collect", "runs/never", "--tasks", "push_button+0", "--episodes-per-variation", "1000000000"]])
def test_a_count_past_any_benchmarks_is_refused_at_once(args):
    import time

    started = time.perf_counter()
    result = runner.invoke(app, args)
    assert result.exit_code == 2 and "must be at most 100000" in result.output
    assert time.perf_counter() - started < 5


@pytest.mark.parametrize("args, message", [
    (["train-actor", "missing-data"], "dataset folder missing-data does not exist"),
    (["finetune-planner", "DATA", "--val-data", "missing-data"], "dataset folder missing-data does not exist"),
    (["train-actor", "DATA", "--out", "trained"], "trained already holds a trained run; pass --resume"),
    (["finetune-planner", "DATA", "--out", "trained"], "trained already holds a trained run; pass --resume"),
])
def test_a_training_usage_error_comes_before_the_model_libraries_are_imported(tmp_path, two_task_dataset, args, message):
    """torch and transformers take 5-20 s to import: a mistyped folder is answered without them."""
    import subprocess
    import sys

    (tmp_path / "trained" / "model").mkdir(parents=True)
    args = [str(two_task_dataset) if a == "DATA" else a for a in args]
    probe = ("import sys\nfrom clap_cli.main import app\ntry:\n    app(sys.argv[1:], prog_name='clap')\n"
             "except SystemExit as e:\n    print('exit', e.code, 'torch' in sys.modules, 'transformers' in sys.modules)")
    done = subprocess.run([sys.executable, "-c", probe, *args], cwd=tmp_path, capture_output=True, text=True, timeout=120)
    assert done.stdout.strip().splitlines()[-1] == "exit 2 False False", done.stdout + done.stderr
    assert message in " ".join(done.stderr.split()) and "Traceback" not in done.stderr


def test_in_a_log_file_the_libraries_draw_no_progress_bars(tmp_path):
    """transformers draws a "Loading weights" bar per model loaded, in every evaluation worker."""
    import subprocess
    import sys

    probe = "import clap_cli.main, transformers.utils.logging as t; print(t.is_progress_bar_enabled())"
    with open(tmp_path / "log", "w") as log:
        done = subprocess.run([sys.executable, "-c", probe], stdout=subprocess.PIPE, stderr=log, text=True, timeout=120)
    assert done.stdout.strip() == "False"
