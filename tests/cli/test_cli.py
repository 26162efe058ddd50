import imageio.v2 as imageio
from typer.testing import CliRunner

from clap_cli.main import app
from clap_core.data.dataset import Dataset

runner = CliRunner()


def test_help_lists_every_subcommand():
    result = runner.invoke(app, ["--help"])
    assert result.exit_code == 0
    for name in ("tasks", "collect", "finetune-planner", "train-actor", "evaluate", "rollout"):
        assert name in result.output


def test_tasks_lists_the_training_level():
    result = runner.invoke(app, ["tasks", "--level", "train"], terminal_width=200)
    assert result.exit_code == 0
    assert "(train: 31)" in result.output and "put_money_in_safe+1" in result.output


def test_unknown_task_exits_2_with_suggestions():
    result = runner.invoke(app, ["rollout", "--task", "opne drawer"])
    assert result.exit_code == 2
    assert "did you mean" in result.output and "Traceback" not in result.output


def test_rollout_expert_writes_video(tmp_path):
    video = tmp_path / "out.mp4"
    result = runner.invoke(app, ["rollout", "--task", "push the maroon button", "--seed", "3", "--render", str(video),
                                 "--video-size", "64", "--fps", "10"])
    assert result.exit_code == 0, result.output
    assert "success" in result.output and "press the maroon button down" in result.output
    frames = imageio.mimread(video)
    assert len(frames) > 5 and frames[0].shape == (64, 64, 3)
    assert any((f != frames[0]).any() for f in frames[1:])  # sampled during motion, the arm moves


def test_collect_command_and_bad_values(tmp_path):
    out = tmp_path / "ds"
    result = runner.invoke(app, ["collect", str(out), "--tasks", "push_button+4", "--episodes-per-variation", "1",
                                 "--image-size", "32", "--followup-observations", "1"])
    assert result.exit_code == 0, result.output
    assert len(Dataset(out)) == 1
    bad = runner.invoke(app, ["collect", str(tmp_path / "x"), "--tasks", "push_button+4", "--workers", "0"])
    assert bad.exit_code == 1 and "workers must be at least 1" in bad.output
    assert not (tmp_path / "x").exists()  # nothing half-written


def test_config_file_with_unknown_field_is_refused(tmp_path):
    cfg = tmp_path / "c.yaml"
    cfg.write_text("episodes_per_variation: 1\nbogus: 3\n")
    result = runner.invoke(app, ["collect", str(tmp_path / "ds"), "--config", str(cfg)])
    assert result.exit_code == 1 and "unknown config field(s) bogus" in result.output


def test_later_subcommands_say_so_and_fail():
    for name in ("finetune-planner", "train-actor"):
        result = runner.invoke(app, [name])
        assert result.exit_code == 1 and "not implemented yet" in result.output


def test_rollout_refuses_bad_video_settings(tmp_path):
    result = runner.invoke(app, ["rollout", "--task", "push_button+0", "--fps", "0", "--render", str(tmp_path / "v.mp4")])
    assert result.exit_code == 2 and not (tmp_path / "v.mp4").exists()
    result = runner.invoke(app, ["rollout", "--task", "push_button+0", "--camera", "ceiling"])
    assert result.exit_code == 1 and "unknown camera 'ceiling'" in result.output
