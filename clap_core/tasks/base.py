"""The task API of the benchmark (docs/benchmark.md, "What every task defines")."""

from __future__ import annotations

from abc import ABC, abstractmethod
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any, ClassVar, Iterator

import numpy as np

from ..errors import UnknownTaskError
from ..sim.action import Action

if TYPE_CHECKING:
    from .env import TaskEnv


@dataclass(frozen=True)
class Keyframe:
    """One expert keyframe: the action, its step instruction, the task-related objects with their
    world positions at planning time, and the index of the sub-task it belongs to."""

    action: Action
    step: str
    objects: dict[str, tuple[float, float, float]] = field(default_factory=dict)
    subtask: int = 0


@dataclass(frozen=True)
class LanguagePlan:
    """Ordered step instructions grouped into sub-tasks (one sub-task unless the task is long-horizon)."""

    subtasks: tuple[tuple[str, ...], ...]

    @property
    def steps(self) -> tuple[str, ...]:
        return tuple(s for sub in self.subtasks for s in sub)

    def to_json(self) -> list[list[str]]:
        return [list(s) for s in self.subtasks]


class Task(ABC):
    """A task family; an instance is one variation. Subclasses register with `@register`.

    `variations` maps GemBench variation indices to the parameter that makes each variation
    (a colour name, a drawer, an object...)."""

    name: ClassVar[str]
    variations: ClassVar[dict[int, Any]]
    # Whether a scene is kept only once the expert, run on it, succeeds (the next placement is drawn
    # otherwise), as RLBench redraws a placement whose demonstration fails: for tasks whose expert meets
    # scene-dependent dead ends no placement rule rules out. It doubles the cost of a reset.
    scenes_checked_by_expert: ClassVar[bool] = False

    def __init__(self, variation: int):
        if variation not in self.variations:
            raise UnknownTaskError(
                f"task {self.name!r} has no variation {variation}; it has {sorted(self.variations)}")
        self.variation = variation
        self.param = self.variations[variation]

    @property
    def id(self) -> str:
        return f"{self.name}+{self.variation}"

    @abstractmethod
    def build(self, env: "TaskEnv", rng: np.random.Generator) -> None:
        """Load this variation's objects into `env.world` at seeded, collision-free placements."""

    @abstractmethod
    def instructions(self) -> list[str]:
        """Paraphrases of the task instruction (the first one is the canonical one)."""

    @abstractmethod
    def plan(self) -> LanguagePlan:
        """The language plan: what the expert's keyframes' step instructions say, in order."""

    @abstractmethod
    def success(self, env: "TaskEnv") -> bool:
        """Physical success, read from the simulator state."""

    @abstractmethod
    def expert(self, env: "TaskEnv") -> Iterator[Keyframe]:
        """Scripted keyframes, each planned from the true scene state when the previous one is done."""
