"""A task in the simulator: seeded reset, observations, keyframe steps, success."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Callable

import numpy as np

from ..errors import SceneError
from ..sim.action import Action
from ..sim.cameras import CameraConfig, CameraFrame, Cameras
from ..sim.motion import MotionConfig, MotionPlanner, MotionResult
from ..sim.robot import Panda
from ..sim.world import PhysicsConfig, World
from .base import Task
from .object_library import LIBRARY_ID, ObjectLibrary
from .registry import make_task


# placements drawn for a task whose scenes are checked by running its expert (Task.scenes_checked_by_expert)
SCENE_TRIES = 20


@dataclass(frozen=True)
class EnvConfig:
    cameras: CameraConfig = field(default_factory=CameraConfig)
    physics: PhysicsConfig = field(default_factory=PhysicsConfig)
    motion: MotionConfig = field(default_factory=MotionConfig)
    renderer: str = "tiny"  # clap_core.sim.world.RENDERERS


@dataclass
class Observation:
    frames: dict[str, CameraFrame]
    gripper_position: np.ndarray
    gripper_quaternion: np.ndarray
    gripper_open: bool
    joints: np.ndarray


class TaskEnv:
    """One task variation in its own PyBullet client. `reset(seed)` rebuilds the scene from scratch, so
    the same seed gives the same scene and, with the same actions, the same episode."""

    def __init__(self, task: Task | str, config: EnvConfig = EnvConfig()):
        self.task = make_task(task) if isinstance(task, str) else task
        self.config = config
        self.world = World(config.physics, renderer=config.renderer)
        self.robot: Panda | None = None
        self.planner: MotionPlanner | None = None
        self.cameras: Cameras | None = None
        self.instruction = ""
        self.seed: int | None = None

    def reset(self, seed: int) -> None:
        rng = np.random.default_rng(seed)
        self.seed = seed
        if not self.task.scenes_checked_by_expert:
            self._build(rng)
            return
        for _ in range(SCENE_TRIES):
            drawn = rng.bit_generator.state
            self._build(rng)
            if self._expert_solves():
                # the episode starts from the same scene rebuilt untouched: the same draws, the same physics
                rng.bit_generator.state = drawn
                self._build(rng)
                return
        raise SceneError(f"{self.task.id} scene {seed}: the expert solved none of {SCENE_TRIES} placements")

    def build_scene(self, seed: int) -> None:
        """The placement `reset(seed)` draws first, built without the expert's check: what a seed's scene
        holds, at a fraction of a reset's cost (clap_core.tasks.training_objects reads its objects' names)."""
        self.seed = seed
        self._build(np.random.default_rng(seed))

    def _build(self, rng: np.random.Generator) -> None:
        self.world.step_callbacks.clear()
        self.world.reset()
        self.robot = Panda(self.world)
        self.cameras = Cameras(self.world, self.robot.id, self.config.cameras)
        try:
            self.task.build(self, rng)
        except SceneError as e:
            raise SceneError(f"{self.task.id} scene {self.seed}: {e}") from None
        self.world.settle()
        instructions = self.task.instructions()
        self.instruction = instructions[int(rng.integers(len(instructions)))]
        # the planner gets its own stream so that scene sampling and planning stay independent
        self.planner = MotionPlanner(self.world, self.robot, self.config.motion,
                                     np.random.default_rng(rng.integers(2**63)))

    def _expert_solves(self) -> bool:
        """Run the task's expert on the scene as built (no rendering): whether every keyframe had a plan and
        the task succeeded."""
        for keyframe in self.task.expert(self):
            if not self.step(keyframe.action).ok:
                return False
        return self.success()

    def observe(self, render: bool = True) -> Observation:
        pos, quat = self.robot.grasp_pose()
        frames = self.cameras.render_all() if render else {}
        return Observation(frames, pos, quat, self.robot.gripper_open, self.robot.joints())

    def step(self, action: Action) -> MotionResult:
        return self.planner.move(action)

    def success(self) -> bool:
        return bool(self.task.success(self))

    def holding(self, name: str) -> bool:
        """Whether the gripper holds the named body (its grasp constraint, made only on finger contact)."""
        attachment = self.robot.attachment
        return attachment is not None and attachment.body == self.world.bodies[name]

    def on_sim_step(self, callback: Callable[[], None]) -> None:
        """Call `callback` after every physics step (video frames, observations during motion)."""
        self.world.step_callbacks.append(callback)

    def close(self) -> None:
        self.world.close()


_process_envs: dict[tuple[str, EnvConfig], TaskEnv] = {}


def process_env(variation: str, config: EnvConfig) -> TaskEnv:
    """This process's TaskEnv for a variation and config, made once and reused: each reset rebuilds the
    scene, so worker processes keep one client per variation instead of connecting for every episode."""
    key = (variation, config)
    if key not in _process_envs:
        _process_envs[key] = TaskEnv(ObjectLibrary(0) if variation == LIBRARY_ID else variation, config)
    return _process_envs[key]
