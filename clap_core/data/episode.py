"""The on-disk episode format: one compressed .npz per episode, written atomically.

An episode holds observations (each: 4 cameras' RGB, metric depth, object and link ids, camera
matrices; gripper pose, open state and joints) and keyframes (action, step instruction, task-related
objects with positions, sub-task). Observation i is paired with the keyframe action `obs_action[i]`
that follows it: the keyframe observations (`obs_is_keyframe`) are what a policy sees when it chooses
that action, the others are the observations recorded on the way from the previous keyframe.
Depth is stored as float32, so the compression is lossless.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
from typing_extensions import TypedDict

from ..errors import CorruptDataError
from ..sim.action import Action
from ..sim.cameras import CAMERA_NAMES, IMAGE_SIZES
from ..sim.robot import ARM_JOINTS
from ..tasks.base import Keyframe
from ..tasks.env import Observation
from ..validation import MAX_COUNT
from .archive import Spec, read_archive, strict, write_archive

CAMERA_FIELDS = ("rgb", "depth", "object_id", "link_id", "intrinsics", "extrinsics")
COUNTS = range(1, MAX_COUNT + 1)  # observations, keyframes: bounded only so that a forged header allocates nothing


@dataclass(frozen=True)
class Layout:
    """The cameras and image size every observation of a dataset holds, as its meta.json says; the defaults
    bound a file read without its dataset to the sizes any dataset may have."""

    cameras: int | range = range(1, len(CAMERA_NAMES) + 1)
    size: int | range = IMAGE_SIZES

    def observation(self, name: str) -> Spec | None:
        """The layout of one observation's field `name` (None: no such field)."""
        c, s = self.cameras, self.size
        return {"rgb": ((c, s, s, 3), "u"), "depth": ((c, s, s), "f"), "object_id": ((c, s, s), "iu"),
                "link_id": ((c, s, s), "iu"), "intrinsics": ((c, 3, 3), "f"), "extrinsics": ((c, 4, 4), "f"),
                "gripper_pose": ((7,), "f"), "gripper_open": ((), "b"), "joints": ((len(ARM_JOINTS),), "f")}.get(name)

    def episode_member(self, name: str) -> Spec | None:
        if name.startswith("obs/"):
            return self.observation(name.split("/")[1])
        return {"obs_action": ((COUNTS,), "iu"), "obs_is_keyframe": ((COUNTS,), "b"),
                "actions": ((COUNTS, 9), "f")}.get(name)  # Action.to_array's 9 numbers


class _EpisodeHeader(TypedDict):
    task: str
    variation: int
    seed: int
    instruction: str
    plan: list[list[str]]
    cameras: list[str]
    steps: list[str]
    objects: list[dict[str, tuple[float, float, float]]]
    subtasks: list[int]
    extra: dict


@dataclass
class Episode:
    task: str
    variation: int
    seed: int
    instruction: str
    plan: list[list[str]]
    cameras: tuple[str, ...]
    observations: dict[str, np.ndarray]  # field -> array with a leading observation axis
    obs_action: np.ndarray  # (N,) index of the keyframe action each observation is paired with
    obs_is_keyframe: np.ndarray  # (N,) bool
    keyframes: list[Keyframe]
    extra: dict = field(default_factory=dict)

    @property
    def id(self) -> str:
        return f"{self.task}+{self.variation}"

    def keyframe_observation(self, k: int) -> dict[str, np.ndarray]:
        i = int(np.flatnonzero(self.obs_is_keyframe & (self.obs_action == k))[0])
        return {name: arr[i] for name, arr in self.observations.items()}


def stack_observations(observations: list[Observation], cameras: tuple[str, ...]) -> dict[str, np.ndarray]:
    out = {name: np.stack([np.stack([getattr(o.frames[c], name) for c in cameras]) for o in observations])
           for name in CAMERA_FIELDS}
    out["gripper_pose"] = np.stack([np.concatenate([o.gripper_position, o.gripper_quaternion]) for o in observations])
    out["gripper_open"] = np.array([o.gripper_open for o in observations], dtype=bool)
    out["joints"] = np.stack([o.joints for o in observations])
    return out


def episode_filename(task_id: str, seed: int) -> str:
    return f"episodes/{task_id}/seed{seed:06d}.npz"


def write_episode(path: Path, episode: Episode) -> None:
    meta = {
        "task": episode.task,
        "variation": episode.variation,
        "seed": episode.seed,
        "instruction": episode.instruction,
        "plan": episode.plan,
        "cameras": list(episode.cameras),
        "steps": [kf.step for kf in episode.keyframes],
        "objects": [{k: list(v) for k, v in kf.objects.items()} for kf in episode.keyframes],
        "subtasks": [kf.subtask for kf in episode.keyframes],
        "extra": episode.extra,
    }
    # one archive member per observation and field, so that a sample reads only its own observation
    arrays = {f"obs/{k}/{i:05d}": v[i] for k, v in episode.observations.items() for i in range(len(v))}
    arrays["obs_action"] = episode.obs_action.astype(np.int32)
    arrays["obs_is_keyframe"] = episode.obs_is_keyframe.astype(bool)
    arrays["actions"] = np.stack([kf.action.to_array() for kf in episode.keyframes])
    write_archive(path, arrays, meta)


def _inconsistency(arrays: dict[str, np.ndarray], meta: dict) -> str | None:
    """What of an episode's keyframes and observation index does not fit together (None if all does)."""
    if any(name not in arrays for name in ("actions", "obs_action", "obs_is_keyframe")):
        return "lacks its actions or observation index"
    keyframes, index = len(arrays["actions"]), arrays["obs_action"]
    if not np.isfinite(arrays["actions"]).all():
        return "holds an action that is not a finite number"
    if any(len(meta[name]) != keyframes for name in ("steps", "objects", "subtasks")):
        return f"has {keyframes} actions but not as many steps, objects and sub-tasks"
    if len(arrays["obs_is_keyframe"]) != len(index):
        return "has observation flags and indices of different lengths"
    if index.min() < 0 or index.max() >= keyframes:
        return f"pairs an observation with an action outside 0..{keyframes - 1}"
    if set(index[arrays["obs_is_keyframe"].astype(bool)].tolist()) != set(range(keyframes)):
        return "has an action without its keyframe observation"
    if any(not 0 <= sub < len(meta["plan"]) for sub in meta["subtasks"]):
        return f"names a sub-task outside its plan's {len(meta['plan'])}"
    return None


def read_episode(path: Path, with_observations: bool = True, layout: Layout = Layout()) -> Episode:
    """Read and validate one episode file (without its observations if not needed: they are most of its
    size) against its dataset's `layout`; any damage is reported as CorruptDataError naming the file."""
    arrays, meta = read_archive(path, "episode", None if with_observations else lambda k: not k.startswith("obs/"),
                                layout.episode_member, strict(_EpisodeHeader))
    problem = _inconsistency(arrays, meta)
    if problem:
        raise CorruptDataError(f"episode file {path} is damaged or forged: it {problem}")
    try:
        fields: dict[str, list] = {}
        for key in sorted(k for k in arrays if k.startswith("obs/")):
            fields.setdefault(key.split("/")[1], []).append(arrays[key])
        observations = {name: np.stack(values) for name, values in fields.items()}
        if observations and any(len(v) != len(arrays["obs_action"]) for v in observations.values()):
            raise ValueError("not every field has one value per observation")
        keyframes = [
            Keyframe(Action.from_array(a), step, {k: tuple(v) for k, v in objs.items()}, sub)
            for a, step, objs, sub in zip(arrays["actions"], meta["steps"], meta["objects"], meta["subtasks"])
        ]
    except ValueError as e:
        raise CorruptDataError(f"episode file {path} is damaged or forged: {e}") from None
    return Episode(meta["task"], meta["variation"], meta["seed"], meta["instruction"], meta["plan"],
                   tuple(meta["cameras"]), observations, arrays["obs_action"], arrays["obs_is_keyframe"],
                   keyframes, meta["extra"])


def read_observation(path: Path, index: int, layout: Layout = Layout()) -> dict[str, np.ndarray]:
    """One observation of an episode file, decompressing nothing else."""
    suffix = f"/{index:05d}"
    arrays, _ = read_archive(path, "episode", lambda k: k.startswith("obs/") and k.endswith(suffix),
                             layout.episode_member)
    if not arrays:
        raise CorruptDataError(f"episode file {path} has no observation {index}")
    return {key.split("/")[1]: value for key, value in arrays.items()}
