"""`clap finetune-planner` end to end: one optimiser step on the two-variation dataset, and a bad DATA_DIR."""

import json

from typer.testing import CliRunner

from clap_cli.main import app
from clap_core.planner import Planner
from clap_core.tasks.levels import TRAIN

from .conftest import IMAGE_SIZE


def test_one_training_step_through_the_cli(data_dir, tmp_path):
    config = tmp_path / "small.yaml"
    config.write_text(f"image_size: {IMAGE_SIZE}\nval_samples: 1\nmax_new_tokens: 8\nplan_paraphrases: 0\n")
    run = tmp_path / "run"
    result = CliRunner().invoke(app, ["finetune-planner", str(data_dir), "--out", str(run), "--config", str(config),
                                      "--steps", "1", "--batch-size", "2", "--no-last-step"])
    assert result.exit_code == 0, result.output
    saved = json.loads((run / "config.json").read_text())
    assert saved["job"]["planner"]["last_step"] is False and saved["optim"]["steps"] == 1
    # what the planner was shown to ground: the training variations' episodes and object scenes only
    vocabulary = saved["job"]["grounding_vocabulary"]
    assert vocabulary["variations"] == ["open_drawer+0", "push_button+0"]
    assert "button with the maroon base" in vocabulary["objects"]
    assert saved["job"]["tokenizer_sources"]["variations"] == list(TRAIN)  # training-level text only
    assert {"config.json", "model.safetensors", "tokenizer.json"} <= {p.name for p in (run / "model").iterdir()}
    card = (run / "model" / "README.md").read_text()
    assert "# planner" in card and "2 variations" in card and "(the clean protocol)" in card
    assert Planner.from_pretrained(run, device="cpu").config.image_size == IMAGE_SIZE


def test_a_missing_data_dir_exits_2_and_writes_nothing(tmp_path):
    result = CliRunner().invoke(app, ["finetune-planner", str(tmp_path / "nothing"), "--out", str(tmp_path / "run")])
    assert result.exit_code == 2 and "does not exist" in result.output
    assert not (tmp_path / "run").exists()


def test_an_unknown_decoding_exits_2_and_writes_nothing(data_dir, tmp_path):
    result = CliRunner().invoke(app, ["finetune-planner", str(data_dir), "--out", str(tmp_path / "run"),
                                      "--decoding", "beam"])
    assert result.exit_code == 2 and "grammar, free" in result.output
    assert not (tmp_path / "run").exists()
