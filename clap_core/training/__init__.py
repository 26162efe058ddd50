"""The training loop, run folders and optimiser settings shared by the planner and the actor.

    job = PlannerJob(config, data_dir)            # or ActorJob: a TrainingJob
    train(job, "runs/planner", config.optim)      # RUN/config.json, model/, metrics.jsonl, curves.png
"""

from .config import OptimConfig, from_plain, preset_path, resolve_job_config
from .loop import TrainingJob, lr_factor, train
from .run_dir import model_dir, read_config, read_metrics

__all__ = ["OptimConfig", "from_plain", "preset_path", "resolve_job_config",
           "TrainingJob", "lr_factor", "train", "model_dir", "read_config", "read_metrics"]
