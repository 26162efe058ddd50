"""`clap rollout --task` with a person's own words: the scene of the variation they mean, with the words that
made the choice printed; text several variations fit, or none, is refused before anything runs."""

import pytest
from typer.testing import CliRunner

from clap_cli.main import app

runner = CliRunner()


def test_paraphrase_sets_the_meant_scene_and_says_why():
    result = runner.invoke(app, ["rollout", "--task", "pull open the lowest drawer", "--max-steps", "1",
                                 "--image-size", "64"], terminal_width=300)
    assert result.exit_code == 0, result.output
    assert "free text read as open_drawer+0" in result.output and "lowest=bottom" in result.output
    assert "open_drawer+0 seed 0" in result.output  # the episode ran on that variation's scene


@pytest.mark.parametrize("text, message", [
    ("pick up the cup", "did you mean pick_up_cup+8"),
    ("asdf qwerty", "no task's instructions use any word of 'asdf qwerty'"),
])
def test_ambiguous_or_unknown_text_is_one_error_line_and_writes_nothing(tmp_path, text, message):
    video = tmp_path / "v.mp4"
    result = runner.invoke(app, ["rollout", "--task", text, "--render", str(video)], terminal_width=60)
    assert result.exit_code == 2, result.output
    assert result.stdout == ""
    lines = result.stderr.splitlines()
    assert len(lines) == 1 and lines[0].startswith("error: ") and message in lines[0], result.stderr
    assert not video.exists()
