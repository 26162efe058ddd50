import json
import subprocess
from pathlib import Path

import clap_core
from clap_core.evaluation.protocol import EvalConfig
from clap_core.provenance import provenance, recorded_path


def test_provenance_names_the_version_and_the_checkout_commit():
    checkout = Path(clap_core.__file__).resolve().parent.parent
    head = subprocess.run(["git", "-C", str(checkout), "rev-parse", "HEAD"], capture_output=True, text=True,
                          check=True).stdout.strip()
    recorded = provenance()
    assert recorded["version"] == clap_core.__version__ and recorded["git_commit"] == head
    assert isinstance(recorded["git_dirty"], bool)


def test_paths_under_the_working_directory_are_recorded_relative(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    assert recorded_path(tmp_path / "data" / "train") == "data/train"
    assert recorded_path("./runs/../data") == "data"
    assert recorded_path(tmp_path.parent / "elsewhere") == str((tmp_path.parent / "elsewhere").resolve())
    assert recorded_path(None) is None
    run = tmp_path / "runs" / "planner"
    run.mkdir(parents=True)
    (run / "config.json").write_text(json.dumps({"kind": "planner", "job": {}}))
    config = EvalConfig(tasks=("push_button+0",), policy="clap", planner=str(run), actor="oracle")
    assert (config.planner, config.actor) == ("runs/planner", "oracle")
