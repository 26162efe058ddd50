"""The shared training loop on a small regression job: learning, exact resume, run-folder rules, config layering."""

from __future__ import annotations

import dataclasses
import importlib.util
import json
import os
import re
import unittest.mock
from pathlib import Path

import numpy as np
import pytest
import torch
from safetensors.torch import load_file, save_file

from clap_core.errors import ClapError, CorruptDataError, UsageError
from clap_core.folder_lock import LOCK_FILE
from clap_core.provenance import provenance
from clap_core.training import OptimConfig, lr_factor, read_metrics, resolve_job_config, train
from clap_core.training import run_dir as rd


class NoisyLine(torch.utils.data.Dataset):
    """y = 3x - 1 plus noise that changes with the epoch (as augmentation does)."""

    def __init__(self, size: int):
        self.x = torch.linspace(-1, 1, size).unsqueeze(1)
        self.epoch = 0

    def set_epoch(self, epoch: int):
        self.epoch = epoch

    def __len__(self):
        return len(self.x)

    def __getitem__(self, i):
        noise = torch.randn(1, generator=torch.Generator().manual_seed(1000 * self.epoch + i)) * 0.01
        return {"x": self.x[i], "y": 3 * self.x[i] - 1 + noise}


class LineJob:
    kind = "line"

    def __init__(self, size: int = 40):
        self.size = size

    def config_dict(self):
        return {"size": self.size}

    def build_model(self):
        # dropout: a resumed run must restore the RNG to reproduce the curve
        return torch.nn.Sequential(torch.nn.Linear(1, 16), torch.nn.Dropout(0.1), torch.nn.Tanh(), torch.nn.Linear(16, 1))

    def trainable_parameters(self, model):
        return list(model.parameters())

    def train_dataset(self):
        return NoisyLine(self.size)

    def val_dataset(self):
        return NoisyLine(10)

    def collate(self, samples):
        return {k: torch.stack([s[k] for s in samples]) for k in samples[0]}

    def loss(self, model, batch):
        loss = torch.nn.functional.mse_loss(model(batch["x"]), batch["y"])
        return loss, {"mse": loss.item()}

    def validate(self, model, loader):
        errors = [(model(b["x"]) - b["y"]).abs().mean() for b in loader]
        return {"mae": float(torch.stack(errors).mean())}

    def save_model(self, model, directory: Path):
        save_file(model.state_dict(), directory / "model.safetensors")
        (directory / "config.json").write_text(json.dumps(self.config_dict()))

    def load_model(self, directory: Path):
        model = self.build_model()
        model.load_state_dict(load_file(directory / "model.safetensors"))
        return model


OPTIM = OptimConfig(lr=0.05, batch_size=4, grad_accum=2, steps=12, warmup_steps=2, log_every=1, val_every=6,
                    save_every=4, device="cpu")


class Kill(Exception):
    pass


def test_training_lowers_the_loss_and_writes_the_run_folder(tmp_path):
    run = tmp_path / "run"
    last = train(LineJob(), run, dataclasses.replace(OPTIM, steps=40, val_every=40))
    rows = read_metrics(run)
    losses = [r["loss"] for r in rows if "loss" in r]
    assert len(losses) == 40 and sum(losses[-5:]) < 0.2 * sum(losses[:5])
    assert "val/mae" in last and last["val/mae"] < 0.5
    assert (run / "model" / "model.safetensors").exists() and (run / rd.STATE).exists()
    assert not (run / "model" / rd.STATE).exists()  # the model folder is the one to share: no optimiser state
    assert (run / "curves.png").stat().st_size > 1000
    config = json.loads((run / "config.json").read_text())
    assert config["kind"] == "line" and config["optim"]["steps"] == 40 and config["provenance"] == provenance()
    # the checkpoint carries its model card: Hugging Face's metadata block, how far it trained, its validation
    card = (run / "model" / "README.md").read_text()
    assert card.startswith("---\nlicense: apache-2.0\n") and "for 40 of 40 optimiser steps" in card
    assert f"Validation at step 40: mae {last['val/mae']:.4g}" in card


def test_the_same_seed_gives_the_same_weights_and_another_seed_other_ones(tmp_path):
    def weights(name, seed):
        train(LineJob(), tmp_path / name, dataclasses.replace(OPTIM, seed=seed))
        return (tmp_path / name / "model" / "model.safetensors").read_bytes()

    assert weights("a", 1) == weights("b", 1) != weights("c", 2)


def test_resuming_a_finished_run_with_no_more_steps_leaves_its_folder_as_it_was(tmp_path):
    run = tmp_path / "run"
    train(LineJob(), run, OPTIM)
    config = json.loads((run / "config.json").read_text())
    config["provenance"]["git_commit"] = "0" * 40  # trained by other code than this resume's
    (run / "config.json").write_text(json.dumps(config))
    before = {p.relative_to(run): p.read_bytes() for p in sorted(run.rglob("*")) if p.is_file()}
    train(LineJob(), run, OPTIM, resume=True)  # what a rerun of a recipe does with a run it finished
    after = {p.relative_to(run): p.read_bytes() for p in sorted(run.rglob("*")) if p.is_file()}
    assert after == before


def test_resume_after_a_kill_reproduces_the_uninterrupted_run(tmp_path):
    whole = tmp_path / "whole"
    train(LineJob(), whole, OPTIM)

    def kill_at_6(event):
        if event["step"] == 6:
            raise Kill

    cut = tmp_path / "cut"
    with pytest.raises(Kill):
        train(LineJob(), cut, OPTIM, progress=kill_at_6)
    with pytest.raises(UsageError, match="--resume"):
        train(LineJob(), cut, OPTIM)  # a trained run is never silently overwritten
    config = json.loads((cut / "config.json").read_text())
    config["provenance"]["git_commit"] = "0" * 40  # started by other code: resuming is no other config
    (cut / "config.json").write_text(json.dumps(config))
    train(LineJob(), cut, OPTIM, resume=True)
    assert json.loads((cut / "config.json").read_text())["provenance"] == provenance()
    def without_timing(rows):
        return [{k: v for k, v in r.items() if k != "samples_per_s"} for r in rows]

    assert without_timing(read_metrics(cut)) == without_timing(read_metrics(whole))
    a, b = load_file(whole / "model" / "model.safetensors"), load_file(cut / "model" / "model.safetensors")
    assert all(torch.equal(a[k], b[k]) for k in a)


def test_a_run_folder_with_another_config_is_refused_before_anything_is_written(tmp_path):
    run = tmp_path / "run"
    train(LineJob(), run, dataclasses.replace(OPTIM, steps=2))
    def state():  # but the lock file, which says who holds the folder
        return {p: p.stat().st_mtime_ns for p in run.rglob("*") if p.name != LOCK_FILE}

    before = state()
    with pytest.raises(UsageError, match="another config"):
        train(LineJob(size=30), run, dataclasses.replace(OPTIM, steps=2), resume=True)
    assert state() == before


def test_resume_with_more_steps_extends_the_run_over_the_recomputed_schedule(tmp_path):
    whole, short = tmp_path / "whole", tmp_path / "short"
    train(LineJob(), whole, OPTIM)
    train(LineJob(), short, dataclasses.replace(OPTIM, steps=6))
    before = {p: p.stat().st_mtime_ns for p in short.rglob("*") if p.name != LOCK_FILE}
    with pytest.raises(UsageError, match="another config"):  # a longer run, but not another one
        train(LineJob(), short, dataclasses.replace(OPTIM, steps=12, lr=0.01), resume=True)
    with pytest.raises(UsageError, match="at step 6, past the 4 steps"):
        train(LineJob(), short, dataclasses.replace(OPTIM, steps=4), resume=True)
    assert {p: p.stat().st_mtime_ns for p in short.rglob("*") if p.name != LOCK_FILE} == before
    train(LineJob(), short, OPTIM, resume=True)
    rows = [r for r in read_metrics(short) if "loss" in r]
    assert [r["step"] for r in rows] == list(range(1, 13))
    assert json.loads((short / "config.json").read_text())["optim"]["steps"] == 12
    # from step 7 on the learning rate is the 12-step schedule's, as in a run asked for 12 steps from the start
    whole_lr = {r["step"]: r["lr"] for r in read_metrics(whole) if "lr" in r}
    assert [r["lr"] for r in rows[6:]] == pytest.approx([whole_lr[s] for s in range(7, 13)])
    assert rows[5]["lr"] == pytest.approx(OPTIM.lr * OPTIM.min_lr_ratio)  # the 6-step run had ended its cosine


@pytest.mark.parametrize("out", ["/proc/clap-run", "file/run"])
def test_an_unwritable_run_folder_is_a_usage_error(tmp_path, monkeypatch, out):
    monkeypatch.chdir(tmp_path)
    Path("file").write_text("not a folder")
    with pytest.raises(UsageError, match=r"run folder .* cannot be (created|written)"):
        train(LineJob(), Path(out), OPTIM)


def test_an_interrupted_checkpoint_swap_is_read_as_is_and_recovered_by_the_resumed_run(tmp_path):
    run = tmp_path / "run"
    train(LineJob(), run, dataclasses.replace(OPTIM, steps=2))
    (run / "model").rename(run / ".model.old")  # killed between the two renames of a swap
    (run / ".model.tmp").mkdir()
    # a reader (rollout, evaluate) loads the previous checkpoint and changes nothing: a live run may own the swap
    assert rd.model_dir(run) == run / ".model.old"
    assert (run / ".model.tmp").is_dir() and not (run / "model").exists()
    train(LineJob(), run, dataclasses.replace(OPTIM, steps=2), resume=True)  # the writer recovers the swap
    assert (run / "model" / "model.safetensors").exists() and rd.read_state(run)["step"] == 2
    assert not (run / ".model.tmp").exists() and not (run / ".model.old").exists()


def _step_of_the_model(run: Path) -> int:
    return int(re.search(r"for (\d+) of \d+ optimiser steps", (run / "model" / "README.md").read_text())[1])


def test_a_run_killed_after_the_new_model_came_in_resumes_with_that_model_and_its_own_state(tmp_path):
    run = tmp_path / "run"

    def killed_between_the_model_and_its_state(original):
        def replace(src, dst):
            if Path(src).name == ".training_state.tmp.pt" and (run / rd.STATE).exists():
                raise Kill  # the second checkpoint's (step 8) model is in, its state not yet
            original(src, dst)
        return replace

    with unittest.mock.patch.object(rd.os, "replace", killed_between_the_model_and_its_state(os.replace)):
        with pytest.raises(Kill):
            train(LineJob(), run, OPTIM)
    assert _step_of_the_model(run) == 8 and rd.read_state(run)["step"] == 4 and (run / ".training_state.tmp.pt").exists()
    train(LineJob(), run, OPTIM, resume=True)  # recover finishes the swap: the state of step 8 follows its model
    resumed = [r["loss"] for r in read_metrics(run) if "loss" in r]
    whole = tmp_path / "whole"
    train(LineJob(), whole, OPTIM)
    assert resumed == [r["loss"] for r in read_metrics(whole) if "loss" in r]  # as if never interrupted
    assert not (run / ".training_state.tmp.pt").exists() and rd.read_state(run)["step"] == 12


def test_a_run_folder_that_kept_its_state_inside_the_model_still_resumes_and_moves_it_out(tmp_path):
    old_layout, new_layout = tmp_path / "old", tmp_path / "new"
    for run in (old_layout, new_layout):
        train(LineJob(), run, dataclasses.replace(OPTIM, steps=6))
    os.replace(old_layout / rd.STATE, old_layout / "model" / rd.STATE)  # the layout of folders written before
    for run in (old_layout, new_layout):
        train(LineJob(), run, OPTIM, resume=True)
    def learnt(run):  # everything but the timings
        return [{k: v for k, v in r.items() if k != "samples_per_s"} for r in read_metrics(run)]
    assert learnt(old_layout) == learnt(new_layout)
    run = old_layout
    assert (run / rd.STATE).exists() and not (run / "model" / rd.STATE).exists()


def test_warmup_then_cosine_schedule():
    assert lr_factor(0, 100, 10, 0.01) == pytest.approx(0.1)
    assert lr_factor(9, 100, 10, 0.01) == pytest.approx(1.0)
    assert lr_factor(10, 100, 10, 0.01) == pytest.approx(1.0)
    assert lr_factor(55, 100, 10, 0.01) == pytest.approx(0.505)
    assert lr_factor(100, 100, 10, 0.01) == pytest.approx(0.01)


@dataclasses.dataclass(frozen=True)
class ToyConfig:
    width: int = 8
    name: str = "toy"
    optim: OptimConfig = dataclasses.field(default_factory=OptimConfig)


def test_job_config_layers_preset_file_and_flags(tmp_path, monkeypatch):
    from clap_core.training import config as training_config

    monkeypatch.setattr(training_config, "PRESETS_DIR", tmp_path)
    (tmp_path / "toy-cpu.yaml").write_text("width: 16\noptim: {lr: 0.1, epochs: 2, batch_size: 4}\n")
    user = tmp_path / "mine.yaml"
    user.write_text("name: mine\noptim: {batch_size: 6}\n")
    cfg = resolve_job_config(ToyConfig, "toy", "cpu", user, {"width": None}, {"steps": 7, "lr": None})
    assert cfg == ToyConfig(width=16, name="mine", optim=OptimConfig(lr=0.1, epochs=None, steps=7, batch_size=6))
    with pytest.raises(UsageError, match="unknown toy preset 'gpu'; available: cpu"):
        resolve_job_config(ToyConfig, "toy", "gpu")
    user.write_text("optim: {batch_sise: 6}\n")
    with pytest.raises(UsageError, match="batch_sise"):
        resolve_job_config(ToyConfig, "toy", "cpu", user)
    with pytest.raises(UsageError, match="lr must be positive"):
        resolve_job_config(ToyConfig, "toy", "cpu", None, {}, {"lr": -1.0})


def test_tensorboard_gets_every_line_of_metrics_jsonl(tmp_path):
    from tensorboard.backend.event_processing.event_accumulator import EventAccumulator

    run = tmp_path / "run"
    train(LineJob(), run, dataclasses.replace(OPTIM, steps=6, val_every=3, save_every=0), log_with="tensorboard")
    events = EventAccumulator(str(run / "trackers" / "clap-line"))
    events.Reload()
    _assert_every_metrics_line_logged(run, lambda tag: [(e.step, e.value) for e in events.Scalars(tag)])


def _assert_every_metrics_line_logged(run, logged):
    """logged(tag) -> the (step, value) pairs a tracker holds: they are metrics.jsonl's, step for step."""
    rows = read_metrics(run)
    for tag in ("loss", "lr", "val/mae"):
        expected = [(r["step"], r[tag]) for r in rows if tag in r]
        got = logged(tag)
        assert [s for s, _ in got] == [s for s, _ in expected] and len(expected) >= 2
        np.testing.assert_allclose([v for _, v in got], [v for _, v in expected], rtol=1e-6)


@pytest.mark.parametrize("name", ["mlflow", "trackio"])
def test_mlflow_and_trackio_get_every_line_of_metrics_jsonl(tmp_path, monkeypatch, name):
    """Read back from each tracker's own local store (mlflow's file store, trackio's SQLite)."""
    pytest.importorskip(name)
    monkeypatch.setenv("MLFLOW_TRACKING_URI", (tmp_path / "mlruns").as_uri())
    monkeypatch.setenv("MLFLOW_ALLOW_FILE_STORE", "true")  # mlflow 3 prefers a database; a folder is enough here
    monkeypatch.setenv("TRACKIO_DIR", str(tmp_path / "trackio"))
    run = tmp_path / "run"
    train(LineJob(), run, dataclasses.replace(OPTIM, steps=6, val_every=3, save_every=0), log_with=name)
    if name == "mlflow":
        from mlflow.tracking import MlflowClient

        client = MlflowClient((tmp_path / "mlruns").as_uri())
        [tracked] = client.search_runs([client.get_experiment_by_name("clap-line").experiment_id])
        assert tracked.info.run_name == "run"

        def logged(tag):
            return sorted((m.step, m.value) for m in client.get_metric_history(tracked.info.run_id, tag))
    else:
        from trackio.sqlite_storage import SQLiteStorage

        lines = SQLiteStorage.get_logs("clap-line", run="run")

        def logged(tag):
            return sorted((line["step"], line[tag]) for line in lines if tag in line)
    _assert_every_metrics_line_logged(run, logged)


def test_mlflow_with_its_own_defaults_trains_or_is_refused_in_one_line_before_anything_is_written(tmp_path, monkeypatch):
    pytest.importorskip("mlflow")
    monkeypatch.chdir(tmp_path)
    monkeypatch.delenv("MLFLOW_TRACKING_URI", raising=False)
    monkeypatch.delenv("MLFLOW_ALLOW_FILE_STORE", raising=False)
    short = dataclasses.replace(OPTIM, steps=2, val_every=0, save_every=0)
    if importlib.util.find_spec("sqlalchemy") is None:  # mlflow-skinny: mlflow's default database cannot open
        with pytest.raises(UsageError, match=r"--log-with mlflow cannot open the tracking store \S+ \(.+\); set "
                                             r"MLFLOW_TRACKING_URI to one this mlflow supports") as refused:
            train(LineJob(), tmp_path / "run", short, log_with="mlflow")
        assert "\n" not in str(refused.value) and not (tmp_path / "run").exists()
    else:
        from mlflow.tracking import MlflowClient

        train(LineJob(), tmp_path / "run", short, log_with="mlflow")
        client = MlflowClient()
        [tracked] = client.search_runs([client.get_experiment_by_name("clap-line").experiment_id])
        assert [m.step for m in client.get_metric_history(tracked.info.run_id, "loss")] == [1, 2]


def test_a_tracker_that_fails_mid_run_is_one_line_and_the_run_resumes(tmp_path, monkeypatch):
    from accelerate import Accelerator

    def server_gone(self, values, step=None, log_kwargs=None):
        if step == 3:
            raise ConnectionError("tracking server at http://mlflow:5000 went away\ntraceback lines")
    monkeypatch.setattr(Accelerator, "log", server_gone)
    run, optim = tmp_path / "run", dataclasses.replace(OPTIM, save_every=2)
    with pytest.raises(ClapError, match=r"^--log-with tensorboard failed at step 3: ConnectionError: tracking server "
                                        r"at http://mlflow:5000 went away$"):
        train(LineJob(), run, optim, log_with="tensorboard")
    monkeypatch.undo()
    assert rd.read_state(run)["step"] == 2
    assert train(LineJob(), run, optim, resume=True) and rd.read_state(run)["step"] == 12


@pytest.mark.parametrize("name", ["nope", *[n for n in ("wandb", "trackio", "mlflow") if importlib.util.find_spec(n) is None]])
def test_a_tracker_that_cannot_run_is_a_usage_error_before_anything_is_written(tmp_path, name):
    with pytest.raises(UsageError, match="unknown tracker" if name == "nope" else f"pip install {name}"):
        train(LineJob(), tmp_path / "run", OPTIM, log_with=name)
    assert not (tmp_path / "run").exists()


class WritesAFile:
    """Unpickling this calls open(path, "w"): what a crafted training_state.pt could run instead."""

    def __init__(self, path: Path):
        self.path = path

    def __reduce__(self):
        return open, (str(self.path), "w")


def test_resume_refuses_a_training_state_that_would_run_code_and_nothing_is_written(tmp_path):
    run = tmp_path / "run"
    train(LineJob(), run, dataclasses.replace(OPTIM, steps=2))
    state, payload = run / rd.STATE, tmp_path / "written-by-the-payload"
    torch.save({"optimizer": WritesAFile(payload), "scheduler": {}, "torch_rng": torch.get_rng_state(), "step": 1}, state)
    torch.load(state, weights_only=False)  # the probe bites: plain unpickling runs it
    assert payload.exists()
    payload.unlink()
    before = {p: p.stat().st_mtime_ns for p in run.rglob("*") if p.name != LOCK_FILE}
    with pytest.raises(CorruptDataError, match="training_state.pt is refused: it holds more than tensors"):
        train(LineJob(), run, dataclasses.replace(OPTIM, steps=2), resume=True)
    assert not payload.exists()
    assert {p: p.stat().st_mtime_ns for p in run.rglob("*") if p.name != LOCK_FILE} == before


def test_a_corrupt_training_state_is_a_corrupt_data_error_naming_it(tmp_path):
    run = tmp_path / "run"
    train(LineJob(), run, dataclasses.replace(OPTIM, steps=2))
    state = run / rd.STATE
    state.write_bytes(state.read_bytes()[:100])  # truncated, as by a full disk
    with pytest.raises(CorruptDataError, match=f"{state} is corrupt or truncated"):
        train(LineJob(), run, dataclasses.replace(OPTIM, steps=2), resume=True)


def test_a_second_run_into_a_folder_in_training_is_refused_naming_the_process(tmp_path):
    run = tmp_path / "run"

    def second_run_at_step_1(event):
        if event["step"] == 1:
            with pytest.raises(UsageError, match=f"run folder {run} is locked by process {os.getpid()}"):
                train(LineJob(), run, dataclasses.replace(OPTIM, steps=2), resume=True)

    train(LineJob(), run, dataclasses.replace(OPTIM, steps=2), progress=second_run_at_step_1)
    assert rd.read_state(run)["step"] == 2
