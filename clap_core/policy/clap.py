"""CLAP as a policy: each step the coarse task planner gives the task-related objects, the step instruction and
a 3D keypoint; the fine-grained action predictor, on the views zoomed around that keypoint, gives the action;
the motion planner executes it.

The planner decodes under its answers' grammar unless `decoding="free"`. It runs round 1 (the current sub-task's plan) when a sub-task begins and round 2 (objects, step,
keypoint) every step, inside a `PlannerSession` that keeps the previous step. A planner failure (output that
does not parse, a pixel off the image, a keypoint outside the scene) is retried once with sampling; if the
retry fails too the policy gives up the episode (reason `planner_failure: ...`): acting on a keypoint the
planner did not produce would score something other than CLAP. Failures and retries are counted per episode.

Diagnosis modes replace one half by the scripted expert, which reads the true scene state:
  planner="oracle": the expert's step instruction and keypoint (its next keyframe's position) - scores the actor;
  actor="oracle":   the expert's next keyframe action, moved to the planner's keypoint - scores the planner.
The expert plans its keyframes as if its own earlier ones had been executed, so an oracle half is exact only
while the other half follows it closely.
"""

from __future__ import annotations

import numpy as np

from ..geometry import fuse_observation, render_views, stack_frames
from ..tasks.env import Observation, TaskEnv
from .base import History, Policy


def observation_cloud(observation: Observation):
    """The fused world-frame cloud of a live observation (all cameras), as the datasets fuse stored ones."""
    return fuse_observation(stack_frames(observation.frames))


def gripper_pose(observation: Observation) -> np.ndarray:
    return np.concatenate([observation.gripper_position, observation.gripper_quaternion]).astype(np.float32)


class ClapPolicy(Policy):
    """planner: a Planner (`Planner.from_pretrained`), actor: an Actor, or None for an oracle half; either may be
    a model server's client (clap_core.policy.model_server). `registry.make_policy` builds one from run folders."""

    def __init__(self, planner, actor):
        self.planner, self.actor = planner, actor
        # an oracle half reads the true scene state through the env; the other half still needs the cameras
        self.privileged = planner is None or actor is None
        self.last_step = None  # the planner's output of the last step and the views it saw (for videos)
        self.last_views = None

    def reset(self, env: TaskEnv) -> None:
        self._expert = env.task.expert(env) if self.privileged else None
        self._session = None
        self.stats = {"planner_retries": 0, "planner_failures": 0}
        self.last_step, self.last_views, self.last_keypoint = None, None, None
        self._failure = ""

    def act(self, observation: Observation, instruction: str, history: History):
        cloud = observation_cloud(observation)
        if self._session is None and self.planner is not None:
            # the instruction as the user typed it, not the matched variation's: language generalisation
            self._session = self.planner.session(instruction)
        expert = next(self._expert, None) if self._expert is not None else None
        if self.privileged and expert is None:
            return None  # the expert has no keyframe left: the oracle half cannot go on
        if self.planner is None:
            step, keypoint = expert.step, np.asarray(expert.action.position, dtype=np.float32)
        else:
            planned = self._plan(cloud)
            if planned is None:
                return None
            step, keypoint = planned.step, np.asarray(planned.keypoint, dtype=np.float32)
        self.last_keypoint = keypoint
        if self.actor is None:
            action = expert.action.moved_to(keypoint)
        else:
            action = self.actor.predict(cloud.points, cloud.colors, keypoint, step, gripper_pose(observation),
                                        observation.gripper_open).action
        return action, step

    def _plan(self, cloud):
        views = render_views(cloud.points, cloud.colors, self.planner.geometry)
        self.last_views = views
        planned = self._session.step(views)
        if planned.error is not None:
            self.stats["planner_retries"] += 1
            planned = self._session.step(views, sample=True)
        self.last_step = planned
        if planned.error is not None:
            self.stats["planner_failures"] += 1
            self._failure = f"planner_failure: {planned.error}"
            return None
        return planned

    def stop_reason(self) -> str:
        return self._failure or super().stop_reason()

    def episode_stats(self) -> dict:
        return dict(self.stats)

    def video_panel(self, size: int):
        if self.last_views is None or self.last_step is None:
            return None
        from ..evaluation.overlay import planner_panel
        planned = self.last_step
        keypoint = None if planned.error is not None else planned.keypoint_pixels
        step = f"planner failed: {planned.error}" if planned.error is not None else planned.step
        return planner_panel(self.last_views.rgb, keypoint, planned.objects, step, size)


class Rvt2Policy(Policy):
    """The RVT-2 baseline: a coarse multi-view transformer finds the keypoint on the whole scene, a fine one
    gives the action on the views zoomed around it; both read the whole task description."""

    def __init__(self, model):
        """model: an RVT2 (`RVT2.from_pretrained`) or a model server's client for one."""
        self.model = model

    def act(self, observation: Observation, instruction: str, history: History):
        cloud = observation_cloud(observation)
        prediction = self.model.predict(cloud.points, cloud.colors, instruction, gripper_pose(observation),
                                        observation.gripper_open)
        self.last_keypoint = np.asarray(prediction.crop.centre, dtype=np.float32)
        return prediction.action, instruction
