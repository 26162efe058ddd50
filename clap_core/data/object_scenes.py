"""Object-position scenes for the planner: random scenes of a task (no expert), the arrangement moved by a
random rigid transform, one RGB-D observation and every object's 3D position under its description.

The transform is planar (a yaw about the arrangement's centre and a horizontal shift): the subset of
SE(3) that keeps objects standing on the table.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pybullet as pb
from typing_extensions import TypedDict

from ..sim.robot import BASE_POSITION
from ..sim.transforms import quat_from_yaw
from ..tasks.env import TaskEnv
from .archive import read_archive, strict, write_archive
from .episode import Layout, stack_observations

TABLE_REGION = ((-0.10, -0.45), (0.75, 0.45))  # where moved objects must stay, x-y
ROBOT_CLEARANCE = 0.25  # m from the robot base


@dataclass(frozen=True)
class ObjectSceneConfig:
    max_yaw: float = np.pi
    max_shift: float = 0.10
    tries: int = 20


@dataclass
class ObjectScene:
    task: str
    variation: int
    seed: int
    cameras: tuple[str, ...]
    observation: dict[str, np.ndarray]  # fields as an episode's observations, without the leading axis
    objects: dict[str, tuple[float, float, float]]  # description -> world position (bounding-box centre)
    transform: dict

    @property
    def id(self) -> str:
        return f"{self.task}+{self.variation}"


def object_scene_filename(variation_id: str, seed: int) -> str:
    return f"object_scenes/{variation_id}/seed{seed:06d}.npz"


def body_box(env: TaskEnv, body: int) -> tuple[np.ndarray, np.ndarray]:
    """Bounding box of a body over all its links."""
    c = env.world.client
    boxes = [pb.getAABB(body, link, physicsClientId=c) for link in range(-1, pb.getNumJoints(body, physicsClientId=c))]
    return np.min([b[0] for b in boxes], axis=0), np.max([b[1] for b in boxes], axis=0)


def _inside_table(env: TaskEnv, bodies) -> bool:
    (x0, y0), (x1, y1) = TABLE_REGION
    for body in bodies:
        lo, hi = body_box(env, body)
        if lo[0] < x0 or lo[1] < y0 or hi[0] > x1 or hi[1] > y1:
            return False
        centre = (lo[:2] + hi[:2]) / 2
        if np.hypot(*(centre - np.asarray(BASE_POSITION[:2]))) < ROBOT_CLEARANCE:
            return False
    return True


def _move_arrangement(env: TaskEnv, rng: np.random.Generator, config: ObjectSceneConfig) -> dict:
    """Apply a random planar rigid transform to every task object; the identity if no draw keeps them on the table."""
    c = env.world.client
    bodies = list(env.world.scene_objects().values())
    poses = {b: pb.getBasePositionAndOrientation(b, physicsClientId=c) for b in bodies}
    centre = np.mean([np.asarray(p[0][:2]) for p in poses.values()], axis=0)
    for _ in range(config.tries):
        yaw = rng.uniform(-config.max_yaw, config.max_yaw)
        shift = rng.uniform(-config.max_shift, config.max_shift, 2)
        turn = quat_from_yaw(yaw)
        rot = np.array([[np.cos(yaw), -np.sin(yaw)], [np.sin(yaw), np.cos(yaw)]])
        for body, (pos, quat) in poses.items():
            xy = rot @ (np.asarray(pos[:2]) - centre) + centre + shift
            _, new_quat = pb.multiplyTransforms((0, 0, 0), turn, (0, 0, 0), quat)
            pb.resetBasePositionAndOrientation(body, (*xy, pos[2]), new_quat, physicsClientId=c)
        if _inside_table(env, bodies):
            return {"yaw": float(yaw), "shift": [float(v) for v in shift], "centre": [float(v) for v in centre]}
    for body, (pos, quat) in poses.items():
        pb.resetBasePositionAndOrientation(body, pos, quat, physicsClientId=c)
    return {"yaw": 0.0, "shift": [0.0, 0.0], "centre": [float(v) for v in centre]}


def record_object_scene(env: TaskEnv, seed: int, config: ObjectSceneConfig = ObjectSceneConfig()) -> ObjectScene:
    env.reset(seed)
    rng = np.random.default_rng([seed, 1])  # a stream apart from the scene sampling of the same seed
    transform = _move_arrangement(env, rng, config)
    env.world.settle()
    cameras = tuple(env.config.cameras.names)
    observation = {k: v[0] for k, v in stack_observations([env.observe()], cameras).items()}
    objects = {}
    for name, body in env.world.scene_objects().items():
        lo, hi = body_box(env, body)
        objects[env.world.descriptions[name]] = tuple(float(v) for v in (lo + hi) / 2)
    return ObjectScene(env.task.name, env.task.variation, seed, cameras, observation, objects, transform)


def write_object_scene(path, scene: ObjectScene) -> None:
    meta = {"task": scene.task, "variation": scene.variation, "seed": scene.seed, "cameras": list(scene.cameras),
            "objects": {k: list(v) for k, v in scene.objects.items()}, "transform": scene.transform}
    write_archive(path, {f"obs/{k}": v for k, v in scene.observation.items()}, meta)


class _SceneHeader(TypedDict):
    task: str
    variation: int
    seed: int
    cameras: list[str]
    objects: dict[str, tuple[float, float, float]]
    transform: dict


def read_object_scene(path, with_observation: bool = True, layout: Layout = Layout()) -> ObjectScene:
    """with_observation=False: the metadata only (objects and their positions), nothing decompressed; each
    field checked against its dataset's `layout` before it is."""
    arrays, meta = read_archive(path, "object scene", None if with_observation else (lambda name: False),
                                lambda name: layout.observation(name[4:]) if name.startswith("obs/") else None,
                                strict(_SceneHeader))
    return ObjectScene(meta["task"], meta["variation"], meta["seed"], tuple(meta["cameras"]),
                       {k[4:]: v for k, v in arrays.items() if k.startswith("obs/")},
                       {k: tuple(v) for k, v in meta["objects"].items()}, meta["transform"])
