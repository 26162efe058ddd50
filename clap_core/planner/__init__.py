"""The coarse task planner (the paper's Section 4.1): Qwen2.5-VL fine-tuned to plan a sub-task from the
task description, then, from the three canonical views, to name and point at the task-related objects,
give the step instruction and point at its keypoint.

    config = resolve_planner_config("cpu", steps=200)          # presets: examples/configs/planner-*.yaml
    train(build_job("data/", config), "runs/planner", config.optim)
    session = Planner.from_pretrained("runs/planner").session("open the top drawer")
    out = session.step(views)                                   # PlannerStep: objects, plan, step, keypoint
"""

from .config import PlannerConfig, resolve_planner_config
from .prompts import MalformedOutputError, PixelOffImageError, PlannerOutputError
from .session import Planner, PlannerSession, PlannerStep
from .training import PlannerJob, build_job

__all__ = ["PlannerConfig", "resolve_planner_config", "MalformedOutputError", "PixelOffImageError",
           "PlannerOutputError", "Planner", "PlannerSession", "PlannerStep", "PlannerJob", "build_job"]
