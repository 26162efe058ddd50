"""Running the scripted expert in the simulator and recording what a learner needs."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..errors import SceneError
from ..tasks.env import TaskEnv
from .episode import Episode, stack_observations


@dataclass(frozen=True)
class RecordingConfig:
    followup_observations: int = 5  # m: observations recorded after each keyframe on the way to the next
    followup_interval_s: float = 0.05  # sim time between them (RLBench's 20 Hz control rate)


def record_expert_episode(env: TaskEnv, seed: int, config: RecordingConfig = RecordingConfig()
                          ) -> tuple[Episode | None, str]:
    """One expert episode from `seed`: the episode, or None and why it was not a success (a scene the
    task cannot lay out included)."""
    try:
        env.reset(seed)
    except SceneError as e:
        return None, f"scene_error: {e}"
    observations, obs_action, obs_is_keyframe, keyframes = [], [], [], []
    interval = max(1, round(config.followup_interval_s * env.world.physics.rate_hz))
    sim_steps = 0

    def record_followup():
        nonlocal sim_steps
        sim_steps += 1
        if sim_steps % interval == 0 and sim_steps // interval <= config.followup_observations:
            observations.append(env.observe())
            obs_action.append(len(keyframes) - 1)
            obs_is_keyframe.append(False)

    env.on_sim_step(record_followup)
    for keyframe in env.task.expert(env):
        observations.append(env.observe())
        obs_action.append(len(keyframes))
        obs_is_keyframe.append(True)
        keyframes.append(keyframe)
        sim_steps = 0
        result = env.step(keyframe.action)
        if not result.ok:
            return None, f"keyframe {len(keyframes) - 1} ({keyframe.step!r}): {result.reason}"
    if not env.success():
        return None, "the expert's keyframes ran but the success check failed"
    cameras = tuple(env.config.cameras.names)
    episode = Episode(env.task.name, env.task.variation, seed, env.instruction, env.task.plan().to_json(), cameras,
                      stack_observations(observations, cameras), np.array(obs_action), np.array(obs_is_keyframe),
                      keyframes)
    return episode, ""
