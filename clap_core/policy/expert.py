"""The scripted expert as a policy: it reads the true scene state, as the demonstrations were made."""

from __future__ import annotations

from ..tasks.env import TaskEnv
from .base import History, Policy


class ExpertPolicy(Policy):
    privileged = True
    renders = False

    def reset(self, env: TaskEnv) -> None:
        self._keyframes = env.task.expert(env)

    def act(self, observation, instruction, history: History):
        keyframe = next(self._keyframes, None)
        return None if keyframe is None else (keyframe.action, keyframe.step)
