"""Experiment trackers beside RUN/metrics.jsonl, which stays the record (curves, resume and validation read it):
with `--log-with NAME` every line written to metrics.jsonl is also sent to accelerate's tracker NAME, at its
optimiser step. Off by default.

    tensorboard   RUN/trackers/clap-<kind>/events.out.tfevents.*  (`tensorboard --logdir runs/`)
    wandb         project clap-<kind>, run named after RUN, its local files under RUN/trackers/
    trackio       project clap-<kind>, run named after RUN
    mlflow        experiment clap-<kind>, run named after RUN, at MLFLOW_TRACKING_URI (mlflow's own default if unset);
                  the store is opened before training, and one this mlflow cannot use is refused with what to set

A resumed run starts a new tracker run that continues at the checkpoint's step.
"""

from __future__ import annotations

import contextlib
import importlib.util
from pathlib import Path

from ..errors import ClapError, UsageError

TRACKERS = ("tensorboard", "wandb", "trackio", "mlflow")
TRACKER_DIR = "trackers"


def check_log_with(name: str | None) -> str | None:
    """A tracker that can run here, or None; accelerate would drop a tracker whose package is missing
    without a word, so that is an error here."""
    if name is None:
        return None
    if name not in TRACKERS:
        raise UsageError(f"unknown tracker {name!r} for --log-with; available: {', '.join(TRACKERS)}")
    if importlib.util.find_spec(name) is None:
        raise UsageError(f"--log-with {name} needs the {name} package: pip install {name}")
    if name == "mlflow":
        _check_mlflow_store()
    return name


def _check_mlflow_store() -> None:
    """Open mlflow's tracking store as accelerate will: mlflow 3 wants a database by default, which mlflow-skinny
    cannot open, and keeps its file store behind MLFLOW_ALLOW_FILE_STORE; found here, before the data and the
    models load, either is one line saying what to set instead of a traceback once training has started."""
    import mlflow

    uri = mlflow.get_tracking_uri()
    try:
        mlflow.search_experiments(max_results=1)
    except Exception as e:  # mlflow raises its own and its backends' errors alike: each is the same refusal
        reason = str(e).strip().split(". ")[0].splitlines()[0][:200] or type(e).__name__
        raise UsageError(
            f"--log-with mlflow cannot open the tracking store {uri} ({reason}); set MLFLOW_TRACKING_URI to one "
            "this mlflow supports: a tracking server (http://HOST:5000), sqlite:///mlflow.db (the full mlflow "
            "package, not mlflow-skinny) or file:./mlruns with MLFLOW_ALLOW_FILE_STORE=true") from None


def accelerator_options(name: str | None, run_dir: Path) -> dict:
    """Accelerator(...) keyword arguments for tracker `name` (none when off)."""
    if name is None:
        return {}
    from accelerate.utils import ProjectConfiguration

    return {"log_with": name, "project_config": ProjectConfiguration(project_dir=str(run_dir),
                                                                     logging_dir=str(run_dir / TRACKER_DIR))}


def start_trackers(accelerator, name: str | None, run_dir: Path, config: dict) -> None:
    """Open the tracker's run with the run's resolved config as its hyper-parameters."""
    if name is None:
        return
    run_dir = Path(run_dir)
    init = {"wandb": {"name": run_dir.name, "dir": str(run_dir / TRACKER_DIR)}, "trackio": {"name": run_dir.name},
            "mlflow": {"run_name": run_dir.name}}
    (run_dir / TRACKER_DIR).mkdir(exist_ok=True)
    with tracker_errors(name, "could not start its run"):
        accelerator.init_trackers(f"clap-{config['kind']}", config=hyperparameters(config),
                                  init_kwargs={name: init.get(name, {})})


@contextlib.contextmanager
def tracker_errors(name: str | None, doing: str):
    """A tracker's failure (a server gone, a store that refuses) as one line; metrics.jsonl and the checkpoints
    are the record, so the run resumes with --resume."""
    try:
        yield
    except Exception as e:  # each tracker raises its own kinds
        reason = (str(e).strip().splitlines() or [""])[0][:200]
        raise ClapError(f"--log-with {name} {doing}: {type(e).__name__}: {reason}") from None


def hyperparameters(config: dict, prefix: str = "") -> dict:
    """The nested run config as flat key/value pairs of the types every tracker takes (lists as text)."""
    flat = {}
    for key, value in config.items():
        if isinstance(value, dict):
            flat |= hyperparameters(value, f"{prefix}{key}/")
        else:
            flat[f"{prefix}{key}"] = value if isinstance(value, (bool, int, float, str)) else str(value)
    return flat
