"""The training loop, run folders and optimiser settings shared by the planner and the actor.

    job = PlannerJob(config, data_dir)            # or ActorJob: a TrainingJob
    train(job, "runs/planner", config.optim)      # RUN/config.json, model/, metrics.jsonl, curves.png

The loop (torch, accelerate) is imported on first use, so that the CLI checks its arguments against run
folders and trackers (run_dir, trackers) before paying for the models' libraries.
"""

import importlib

from .config import OptimConfig, from_plain, preset_path, resolve_job_config
from .run_dir import model_dir, read_config, read_metrics

_FROM_LOOP = ("TrainingJob", "lr_factor", "train")

__all__ = ["OptimConfig", "from_plain", "preset_path", "resolve_job_config", *_FROM_LOOP,
           "model_dir", "read_config", "read_metrics"]


def __getattr__(name: str):
    if name in _FROM_LOOP:
        return getattr(importlib.import_module(".loop", __name__), name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
