"""bench/training_step_split.py measures one (job, data, threads) in a child process: its phases add up to the
step, and the instrumentation sees the rendering on the fly and the cache reads from the view cache."""

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]


@pytest.mark.parametrize("job, data", [("rvt2", "view cache"), ("actor", "on the fly"), ("planner", "on the fly")])
def test_one_measurement_splits_the_step(two_task_dataset, job, data):
    env = os.environ | {"PYTHONPATH": str(ROOT)}
    result = subprocess.run([sys.executable, str(ROOT / "bench" / "training_step_split.py"), "--one", job, data, "1",
                             "--data", str(two_task_dataset), "--steps", "1"],
                            capture_output=True, text=True, env=env, cwd=ROOT, timeout=300)
    assert result.returncode == 0, result.stderr[-3000:]
    m = json.loads(result.stdout.strip().splitlines()[-1])
    assert set(m["ms"]) == {"read obs", "fuse", "render", "cache read", "sample, rest", "collate", "forward",
                            "backward", "optimiser"}
    assert min(m["ms"].values()) >= 0
    assert sum(m["ms"].values()) == pytest.approx(m["step_ms"], rel=0.05)
    assert m["samples_per_s"] == pytest.approx(m["batch"] * 1e3 / m["step_ms"], rel=0.05)
    if data == "view cache":
        assert m["ms"]["cache read"] > 0 and m["ms"]["render"] == m["ms"]["read obs"] == 0
    else:  # (a planner batch may hold text-only conversations only)
        assert m["ms"]["cache read"] == 0 and (m["ms"]["render"] > 0 or job == "planner")
