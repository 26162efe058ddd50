"""`evaluate --ray` and `collect --ray` on a local Ray cluster of 2 CPUs: the multiprocessing run's results
(the same episodes, array for array), also when a worker is killed mid-unit (Ray reruns its task); a learned
policy's models on a model server give the results the models loaded in the evaluating process give."""

import functools
import json
import os
import signal
import shutil
import sys
from pathlib import Path

import numpy as np
import pytest
import ray
from ray import cloudpickle
from typer.testing import CliRunner

from clap_cli.main import app
from clap_core.data.collect import CollectConfig, collect
from clap_core.data.dataset import Dataset
from clap_core.evaluation.protocol import SERVED, EvalConfig, evaluate, read_results
from clap_core.files import read_jsonl
from clap_core.errors import CorruptDataError
from clap_core.evaluation.summary import write_summary
from clap_core.policy.expert import ExpertPolicy

pytestmark = pytest.mark.xdist_group("test_parallel_ray")  # one xdist worker builds the local Ray cluster once

SMALL = dict(tasks=("push_button+0",), seeds=(200, 300), episodes=2, image_size=32)


class KilledOnce(ExpertPolicy):
    """The expert; the first worker process that resets it is killed outright (SIGKILL, as the OOM killer or a
    lost node would), leaving `marker` behind so that the rerun lives."""

    def __init__(self, marker: str):
        super().__init__()
        self.marker = Path(marker)

    def reset(self, env):
        super().reset(env)
        if not self.marker.exists():
            self.marker.write_text(str(os.getpid()))
            os.kill(os.getpid(), signal.SIGKILL)


@pytest.fixture(scope="module")
def local_ray():
    ray.init(num_cpus=2, include_dashboard=False, log_to_driver=False)
    cloudpickle.register_pickle_by_value(sys.modules[__name__])  # workers cannot import this test module
    yield
    ray.shutdown()


@pytest.fixture(scope="module")
def multiprocessing_run(tmp_path_factory):
    out = tmp_path_factory.mktemp("multiprocessing")
    list(evaluate(out, EvalConfig(**SMALL, workers=2))[1])
    return out


def outcomes(out: Path) -> list[dict]:
    """results.jsonl without the wall times, in (variation, seed) order."""
    rows = sorted(read_results(out), key=lambda r: (r["variation_id"], r["seed"]))
    return [r | {"episode_records": [{k: v for k, v in e.items() if k != "wall_time_s"} for e in r["episode_records"]]}
            for r in rows]


def test_ray_evaluation_equals_the_multiprocessing_run(local_ray, multiprocessing_run, tmp_path):
    total, results = evaluate(tmp_path, EvalConfig(**SMALL, ray="local"))
    assert total == 4 and len(list(results)) == 4
    assert outcomes(tmp_path) == outcomes(multiprocessing_run)
    assert write_summary(tmp_path) == write_summary(multiprocessing_run)


def test_a_killed_workers_unit_is_rerun(local_ray, multiprocessing_run, tmp_path):
    marker = tmp_path / "killed"
    _, results = evaluate(tmp_path / "eval", EvalConfig(**SMALL, ray="local"),
                          policy_factory=functools.partial(KilledOnce, str(marker)))
    list(results)
    assert marker.exists()  # a worker did die
    assert outcomes(tmp_path / "eval") == outcomes(multiprocessing_run)


def test_ray_collection_equals_the_multiprocessing_one(local_ray, tmp_path):
    config = dict(tasks=("push_button+0",), episodes_per_variation=2, image_size=32, followup_observations=1)
    for name, extra in (("ray", dict(ray="local")), ("multiprocessing", dict(workers=2))):
        total, outcomes = collect(tmp_path / name, CollectConfig(**config, **extra))
        assert total == 2 and all(o.success for o in outcomes)
    rows = {name: sorted(({k: v for k, v in r.items() if k != "bytes"} for r in Dataset(tmp_path / name).index("episodes")),
                         key=lambda r: r["seed"]) for name in ("ray", "multiprocessing")}
    assert rows["ray"] == rows["multiprocessing"] and len(rows["ray"]) == 2
    for row in rows["ray"]:
        with np.load(tmp_path / "ray" / row["file"]) as a, np.load(tmp_path / "multiprocessing" / row["file"]) as b:
            assert sorted(a.files) == sorted(b.files) and all(np.array_equal(a[k], b[k]) for k in a.files)


# a learned policy of untrained tiny models (tests/conftest.py): one unit, one episode of at most two actions
LEARNED = dict(tasks=("push_button+0",), seeds=(200,), episodes=1, max_steps=2, image_size=32)


@pytest.mark.parametrize("policy", ["rvt2", "clap"])
def test_a_model_server_gives_the_results_of_the_models_loaded_here(local_ray, untrained_runs, tmp_path, policy):
    runs = {"checkpoint": str(untrained_runs / "rvt2")} if policy == "rvt2" else \
        {"planner": str(untrained_runs / "planner"), "actor": str(untrained_runs / "actor")}
    list(evaluate(tmp_path / "here", EvalConfig(**(LEARNED | runs), policy=policy))[1])
    list(evaluate(tmp_path / "served", EvalConfig(**(LEARNED | runs), policy=policy, ray="local"))[1])
    assert outcomes(tmp_path / "served") == outcomes(tmp_path / "here")
    assert json.loads((tmp_path / "served" / "config.json").read_text())["model_servers"] == 1  # the default on CPU
    # every forward went to the server: RVT-2's two stages, CLAP's actor once and its planner at least once an action
    actions = sum(e["steps"] for row in read_results(tmp_path / "served") for e in row["episode_records"])
    [served] = read_jsonl(tmp_path / "served" / SERVED)
    assert actions > 0 and served["servers"] == 1
    assert served["stage_requests"] == (2 if policy == "rvt2" else 1) * actions
    assert served["answers"] == 0 if policy == "rvt2" else served["answers"] >= actions


def test_a_damaged_model_behind_a_model_server_is_one_line_naming_the_file(local_ray, untrained_runs, tmp_path):
    shutil.copytree(untrained_runs / "rvt2", tmp_path / "rvt2")
    weights = tmp_path / "rvt2" / "model" / "model.safetensors"
    weights.write_bytes(weights.read_bytes()[:1000])  # truncated, as by a full disk
    with pytest.raises(CorruptDataError, match=f"^the model server could not load the rvt2 policy's models: {weights} "
                                               "is ") as refused:
        list(evaluate(tmp_path / "eval", EvalConfig(**LEARNED, policy="rvt2", checkpoint=str(tmp_path / "rvt2"),
                                                    ray="local"))[1])
    assert "\n" not in str(refused.value)


@pytest.mark.parametrize("args, message", [
    (["--ray", "local", "--model-servers", "-1"], "whole number >= 0"),
    (["--model-servers", "1"], "applies to --ray"),
    (["--ray", "local", "--model-servers", "1", "--policy", "expert"], "no learned model"),
])
def test_a_bad_model_servers_value_is_a_usage_error(tmp_path, args, message):
    result = CliRunner().invoke(app, ["evaluate", "--tasks", "push_button+0", "--out", str(tmp_path / "eval"), *args])
    assert result.exit_code == 2 and message in result.output
    assert not (tmp_path / "eval").exists()
