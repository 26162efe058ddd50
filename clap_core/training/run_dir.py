"""A training run's folder:

    RUN/config.json        kind, the resolved job config and the optimiser config; provenance: the package
                           version and git commit of the code that last started or resumed the run
    RUN/model/             the latest checkpoint: what the job's save_model wrote (config.json + safetensors, or a
                           peft adapter) and its model card (README.md): the folder to share, nothing else in it
    RUN/training_state.pt  the optimiser, scheduler, RNG and step of that checkpoint, for --resume (beside the model,
                           as LeRobot keeps training_state/ beside pretrained_model/, so that sharing the model does
                           not ship it); folders written before kept it inside model/, and still resume
    RUN/metrics.jsonl      one JSON line per logged step and per validation
    RUN/curves.png         loss, learning rate and validation metrics against steps

A checkpoint is written whole into RUN/.model.tmp (its state into RUN/.training_state.tmp.pt) and swapped in by
renames, the model first; a run killed mid-swap leaves the previous checkpoint in RUN/.model.old, which `recover`
puts back, or, once the new model is in, finishes the swap with the new state. So RUN/model either loads as one
consistent checkpoint with its state or does not exist. Only the training run that holds the folder's lock (clap_core.folder_lock)
recovers; readers (rollout, evaluate, a planner or actor loaded for inference) change nothing in the folder:
they read RUN/model, or RUN/.model.old while a swap is under way.

training_state.pt is read with torch's weights_only loader: tensors and plain containers, never pickled
code, since a run folder may come from someone else.
"""

from __future__ import annotations

import json
import os
import pickle
import re
import shutil
import zipfile
from pathlib import Path

from ..errors import ClapError, CorruptDataError, UsageError
from ..files import append_jsonl, read_jsonl, writing, write_jsonl_atomic
from ..folder_lock import check_not_link
from ..validation import check_output_dir

CONFIG, MODEL, METRICS, CURVES, STATE = "config.json", "model", "metrics.jsonl", "curves.png", "training_state.pt"
PROVENANCE = "provenance"  # config.json's record of the code that wrote it: no setting, so a resume may differ in it
_TMP, _OLD, _STATE_TMP = ".model.tmp", ".model.old", ".training_state.tmp.pt"


def recover(run_dir: Path) -> None:
    """Settle an interrupted checkpoint swap. Before the new model came in (RUN/.model.tmp still there) the old
    checkpoint comes back and the new one is dropped; after it, the new state (written whole before the swap
    began) follows it. For the holder of the folder's lock only."""
    run_dir = Path(run_dir)
    if not (run_dir / MODEL).exists() and (run_dir / _OLD).exists():
        os.replace(run_dir / _OLD, run_dir / MODEL)
    elif not (run_dir / _TMP).exists() and (run_dir / _STATE_TMP).exists():
        os.replace(run_dir / _STATE_TMP, run_dir / STATE)
    (run_dir / _STATE_TMP).unlink(missing_ok=True)
    for leftover in (_TMP, _OLD):
        if (run_dir / leftover).exists():
            shutil.rmtree(run_dir / leftover)


def model_dir(run_dir: Path | str) -> Path:
    """The checkpoint folder of a run, for `from_pretrained(run_dir)`; a clear error when there is none."""
    run_dir = Path(run_dir)
    if not run_dir.is_dir():
        raise UsageError(f"{run_dir} does not exist")
    for name in (MODEL, _OLD):  # _OLD: the last whole checkpoint while a swap is under way (or was killed)
        check_not_link(run_dir / name, run_dir, "run folder")  # a reader follows no link out of the run
        if (run_dir / name).is_dir():
            return run_dir / name
    raise UsageError(f"{run_dir} holds no trained model (no {MODEL}/): is it a run folder of "
                     "`clap finetune-planner` or `clap train-actor`?")


def read_state(run_dir: Path) -> dict:
    """A run's training_state.pt (optimiser, scheduler, RNG, step), loaded without unpickling code: anything else
    in it is refused, and a damaged file is a CorruptDataError naming it."""
    import torch

    path = Path(run_dir) / STATE
    if not path.is_file() and (model_dir(run_dir) / STATE).is_file():  # a folder written before the state moved out
        path = model_dir(run_dir) / STATE
    if not path.is_file():
        raise CorruptDataError(f"{path} is missing: the checkpoint cannot be resumed")
    try:
        state = torch.load(path, weights_only=True, map_location="cpu")
    except pickle.UnpicklingError as e:
        found = re.search(r"WeightsUnpickler error: ([^\n]*)", str(e))  # torch's reason, without its advice
        reason = found.group(1).split(". ")[0][:160] if found else type(e).__name__
        raise CorruptDataError(f"{path} is refused: it holds more than tensors and plain values, which loading "
                               f"would run as code ({reason})") from None
    except (RuntimeError, EOFError, OSError, ValueError, zipfile.BadZipFile) as e:
        raise CorruptDataError(f"{path} is corrupt or truncated ({type(e).__name__}: {str(e)[:160]})") from None
    if not isinstance(state, dict) or not {"optimizer", "scheduler", "torch_rng", "step"} <= set(state):
        raise CorruptDataError(f"{path} is not a clap training state (optimizer, scheduler, torch_rng, step)")
    return state


def read_config(run_dir: Path | str) -> dict:
    path = Path(run_dir) / CONFIG
    if not path.is_file():
        raise UsageError(f"{run_dir} is not a training run (no {CONFIG})")
    try:
        return json.loads(path.read_text())
    except json.JSONDecodeError:
        raise ClapError(f"{path} is not valid JSON") from None


def _differences(a, b, prefix="") -> list[str]:
    if isinstance(a, dict) and isinstance(b, dict):
        return [d for k in sorted(set(a) | set(b)) for d in _differences(a.get(k), b.get(k), f"{prefix}{k}.")]
    return [] if a == b else [prefix.rstrip(".")]


# what a resumed run may change: its length (the loop recomputes the schedule over the new total)
EXTENDABLE = ("optim.steps", "optim.epochs")


def prepare(run_dir: Path, config: dict, resume: bool) -> bool:
    """Check that RUN can take this run before anything is written (after `recover` by the lock's holder);
    True when a checkpoint is resumed. Refused: resuming a run with another config (but another length,
    `EXTENDABLE`), starting over a folder
    that holds a trained run, or a folder that cannot be written."""
    has_checkpoint = check_can_start(run_dir, resume)
    if (run_dir / CONFIG).is_file():
        previous = read_config(run_dir)
        previous.pop(PROVENANCE, None)
        diff = [d for d in _differences(previous, config) if not (resume and d in EXTENDABLE)]
        if diff and has_checkpoint:
            raise UsageError(f"{run_dir} holds a run with another config (differs in {', '.join(diff[:6])}); "
                             "choose another --out")
    return has_checkpoint and resume


def check_can_start(run_dir: Path, resume: bool) -> bool:
    """What `prepare` checks without the run's config (the CLI asks before it imports the models): the folder
    can be written and holds no trained run unless resumed. True when it holds a checkpoint."""
    run_dir = check_output_dir(run_dir, "run folder")
    has_checkpoint = (run_dir / MODEL).is_dir()
    if has_checkpoint and not resume:
        raise UsageError(f"{run_dir} already holds a trained run; pass --resume to continue it or choose another --out")
    return has_checkpoint


def save_checkpoint(run_dir: Path, write_model, write_state) -> None:
    """`write_model(folder)` fills a fresh folder and `write_state(path)` the training state's file; together they
    replace RUN/model and RUN/training_state.pt as one unit (see `recover`)."""
    tmp, old, final, state_tmp = run_dir / _TMP, run_dir / _OLD, run_dir / MODEL, run_dir / _STATE_TMP
    with writing(final):
        try:
            if tmp.exists():
                shutil.rmtree(tmp)
            tmp.mkdir(parents=True)
            write_model(tmp)
            write_state(state_tmp)
        except BaseException:  # a full disk, a refused write, an interrupt: the previous checkpoint stays as it was
            state_tmp.unlink(missing_ok=True)  # first: a new state without .model.tmp would mean "swap done"
            shutil.rmtree(tmp, ignore_errors=True)
            raise
        if final.exists():
            os.replace(final, old)
        os.replace(tmp, final)
        os.replace(state_tmp, run_dir / STATE)
        if old.exists():
            shutil.rmtree(old)


def read_metrics(run_dir: Path) -> list[dict]:
    return read_jsonl(Path(run_dir) / METRICS)


def truncate_metrics(run_dir: Path, step: int) -> None:
    """Keep the lines up to the resumed checkpoint's step: what came after it is logged again."""
    write_jsonl_atomic(run_dir / METRICS, [r for r in read_metrics(run_dir) if r["step"] <= step])


def append_metrics(run_dir: Path, row: dict) -> None:
    append_jsonl(run_dir / METRICS, row, sync=False)


def plot_curves(run_dir: Path) -> None:
    """Training loss and learning rate, and every validation metric, against optimiser steps."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    rows = read_metrics(run_dir)
    train_rows = [r for r in rows if "loss" in r]
    val_keys = sorted({k for r in rows for k in r if k.startswith("val/")})
    panels = 2 + len(val_keys)
    cols = min(panels, 3)
    lines = -(-panels // cols)
    fig, axes = plt.subplots(lines, cols, figsize=(4.2 * cols, 3.2 * lines), squeeze=False)
    flat = axes.ravel()
    steps = [r["step"] for r in train_rows]
    flat[0].plot(steps, [r["loss"] for r in train_rows])
    flat[0].set(title="training loss", xlabel="step", yscale="log" if train_rows and min(r["loss"] for r in train_rows) > 0 else "linear")
    flat[1].plot(steps, [r["lr"] for r in train_rows])
    flat[1].set(title="learning rate", xlabel="step")
    for ax, key in zip(flat[2:], val_keys):
        points = [(r["step"], r[key]) for r in rows if key in r]
        ax.plot(*zip(*points), marker="o")
        ax.set(title=key.removeprefix("val/"), xlabel="step")
    for ax in flat[panels:]:
        ax.axis("off")
    fig.tight_layout()
    tmp = run_dir / f".{CURVES}.tmp.png"
    try:
        with writing(run_dir / CURVES):
            fig.savefig(tmp, dpi=90)
            os.replace(tmp, run_dir / CURVES)
    finally:
        plt.close(fig)
        tmp.unlink(missing_ok=True)
