"""Running one episode of a policy: a step is one keyframe reached by the motion planner."""

from __future__ import annotations

import time
from dataclasses import dataclass, field
from typing import Callable

from ..errors import SceneError
from ..policy.base import History, Policy, StepRecord
from ..sim.action import Action
from ..tasks.env import Observation, TaskEnv


@dataclass
class EpisodeResult:
    variation: str
    seed: int
    success: bool
    steps: int
    reason: str  # "" on success; otherwise why the episode ended
    wall_time_s: float
    step_instructions: list[str] = field(default_factory=list)
    policy_stats: dict = field(default_factory=dict)  # the policy's counters (e.g. planner retries)


def run_episode(env: TaskEnv, policy: Policy, seed: int, max_steps: int = 25,
                after_reset: Callable[[], None] | None = None, instruction: str | None = None,
                on_act: Callable[[Observation, Action, str], None] | None = None) -> EpisodeResult:
    """Reset, then act until the policy says done, the task succeeds, a motion fails or the step limit.
    `after_reset` runs once the scene is built (e.g. to start a video). `instruction`: what the policy is told
    (default: the scene's own instruction), e.g. a user's free text matched to this variation. `on_act(observation,
    action, step instruction)` runs after each decision, before the action is executed (e.g. to save clouds)."""
    start = time.perf_counter()
    render = policy.renders  # the expert reads the true state; rendering for it is wasted time
    try:
        env.reset(seed)
    except SceneError as e:  # the same seed fails for every policy, so comparisons stay fair
        return EpisodeResult(env.task.id, seed, False, 0, f"scene_error: {e}", time.perf_counter() - start)
    policy.reset(env)  # before after_reset: a video's first frame must not show the last episode's plan
    if after_reset is not None:
        after_reset()
    history = History()
    reason = ""
    while True:
        if env.success():
            break
        if len(history.steps) >= max_steps:
            reason = f"step_limit: {max_steps} actions without success"
            break
        # rendered only for a decision: the scene an episode ends on is no policy's to read
        observation = env.observe(render)
        decision = policy.act(observation, instruction or env.instruction, history)
        if decision is None:
            reason = policy.stop_reason()
            break
        action, step_instruction = decision
        if on_act is not None:
            on_act(observation, action, step_instruction)
        result = env.step(action)
        history.steps.append(StepRecord(action, step_instruction, result.ok, result.reason))
        if not result.ok:
            reason = result.reason
            break
    success = env.success()
    return EpisodeResult(env.task.id, seed, success, len(history.steps), "" if success else reason,
                         time.perf_counter() - start, [s.step_instruction for s in history.steps],
                         policy.episode_stats())
