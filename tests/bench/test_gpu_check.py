"""bench/gpu_check.sh, the paper presets' GPU measurement, runs end to end at tiny sizes on the CPU (so it is known
to work before a GPU machine is there)."""

import os
import subprocess
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]


def test_gpu_check_tiny_runs_every_check_on_the_cpu(tmp_path):
    out = tmp_path / "gpu.txt"
    env = os.environ | {"PYTHONPATH": str(ROOT), "OMP_NUM_THREADS": "1"}
    result = subprocess.run(["bash", str(ROOT / "bench" / "gpu_check.sh"), "--tiny", "--steps", "1", "--out", str(out)],
                            capture_output=True, text=True, env=env, cwd=tmp_path, timeout=300)
    assert result.returncode == 0, result.stderr[-3000:]
    lines = out.read_text().splitlines()
    assert lines[0].startswith("bench/gpu_check.sh --tiny on cpu")
    for prefix in ("planner (tiny Qwen2.5-VL, LoRA vision+LLM", "CLAP actor (cpu preset", "RVT-2 (cpu preset"):
        [line] = [line for line in lines if line.startswith(prefix)]
        assert "samples_per_s" in line and "trainable" in line
    assert any(line.startswith("observation rendering (tiny, 4 cameras") for line in lines)
    assert any(line.startswith("CLAP policy step on cpu") and "s_per_step" in line for line in lines)
