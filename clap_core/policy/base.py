"""The policy interface: observation, instruction and history in, the next keyframe action (or done) out."""

from __future__ import annotations

from abc import ABC, abstractmethod
from dataclasses import dataclass, field

import numpy as np

from ..sim.action import Action
from ..tasks.env import Observation, TaskEnv


@dataclass
class StepRecord:
    action: Action
    step_instruction: str = ""
    ok: bool = True
    reason: str = ""


@dataclass
class History:
    """What happened so far in the episode: the actions taken and how the motion planner fared."""

    steps: list[StepRecord] = field(default_factory=list)


class Policy(ABC):
    #: a privileged policy (the expert, an oracle half) reads the true scene state through the env it is reset with
    privileged: bool = False
    #: whether act() reads the camera images (rendering them is most of an observation's cost)
    renders: bool = True
    #: a policy that can show what it thinks beside video frames defines video_panel(size) -> (size, size, 3)
    #: uint8 image or None; videos of the others are the camera alone
    video_panel = None
    #: the 3D point (world frame) the last act() aimed at: CLAP's planner keypoint, RVT-2's coarse keypoint;
    #: None where the policy has no keypoint of its own (the expert: its action's position stands for it)
    last_keypoint: np.ndarray | None = None

    def reset(self, env: TaskEnv) -> None:
        """Called after every env.reset, before the first act."""

    def stop_reason(self) -> str:
        """Why act() returned None (recorded as the episode's failure reason)."""
        return "policy_done: the policy stopped before the task succeeded"

    def episode_stats(self) -> dict:
        """Counters of the episode just run (e.g. planner retries), recorded with it."""
        return {}

    @abstractmethod
    def act(self, observation: Observation, instruction: str, history: History) -> tuple[Action, str] | None:
        """The next keyframe action and its step instruction, or None when the policy considers the task done."""
