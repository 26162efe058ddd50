"""Per step of an episode, the fused point cloud the policy saw and the keypoint it aimed at, as PLY files that
open3d writes and open3d, MeshLab or CloudCompare open (`clap rollout --save-clouds DIR`):

    DIR/step01_cloud.ply      the four cameras' points inside the scene cube (world frame, metres), RGB per point
    DIR/step01_keypoint.ply   a red sphere mesh (1 cm radius) centred on the keypoint: the policy's own (CLAP's
                              planner keypoint, RVT-2's coarse one), or the action's position for the expert
    DIR/steps.jsonl           a line per step: step, instruction, keypoint, action (9 numbers), points, files

Each file is written whole under a temporary name, then renamed.
"""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np

from ..errors import ClapError, UsageError
from ..files import append_jsonl
from ..geometry import fuse_observation, stack_frames, to_open3d
from ..policy.base import Policy
from ..sim.action import Action
from ..tasks.env import Observation, TaskEnv
from ..validation import check_output_dir

KEYPOINT_RADIUS = 0.01  # metres
KEYPOINT_COLOR = (1.0, 0.0, 0.0)
STEPS = "steps.jsonl"


def check_clouds_dir(path: Path | str) -> Path:
    """A folder to save clouds in: writable and new or empty, so that no earlier episode's steps mix in."""
    path = check_output_dir(path, "--save-clouds folder")
    if path.is_dir() and any(path.iterdir()):
        raise UsageError(f"--save-clouds folder {path} is not empty; choose a new or empty folder")
    return path


def _write(path: Path, write) -> None:
    """`write(name)` writes through open3d, which picks the format by the suffix and says only whether it worked."""
    tmp = path.with_name(f".{path.stem}.{os.getpid()}.tmp{path.suffix}")
    try:
        if not write(str(tmp)):
            raise OSError("open3d could not write it")
        os.replace(tmp, path)
    except OSError as e:
        raise ClapError(f"could not write {path}: {e}") from None
    finally:
        tmp.unlink(missing_ok=True)


class CloudRecorder:
    """`on_act` for `run_episode`: writes each step's cloud and keypoint into `out_dir`."""

    def __init__(self, out_dir: Path | str, env: TaskEnv, policy: Policy):
        self.out_dir, self.env, self.policy = Path(out_dir), env, policy
        self.steps = 0

    def __call__(self, observation: Observation, action: Action, step_instruction: str) -> None:
        import open3d as o3d

        # a policy that reads no images (the expert) was given none: render the same state now
        frames = observation.frames or self.env.observe().frames
        cloud = to_open3d(fuse_observation(stack_frames(frames)))
        keypoint = self.policy.last_keypoint if self.policy.last_keypoint is not None else action.position
        keypoint = np.asarray(keypoint, dtype=np.float64)
        marker = o3d.geometry.TriangleMesh.create_sphere(radius=KEYPOINT_RADIUS, resolution=10).translate(keypoint)
        marker.paint_uniform_color(KEYPOINT_COLOR)
        self.steps += 1
        names = {"cloud": f"step{self.steps:02d}_cloud.ply", "keypoint_mesh": f"step{self.steps:02d}_keypoint.ply"}
        self.out_dir.mkdir(parents=True, exist_ok=True)
        _write(self.out_dir / names["cloud"], lambda name: o3d.io.write_point_cloud(name, cloud))
        _write(self.out_dir / names["keypoint_mesh"], lambda name: o3d.io.write_triangle_mesh(name, marker))
        append_jsonl(self.out_dir / STEPS, {"step": self.steps, "instruction": step_instruction,
                                            "keypoint": keypoint.round(5).tolist(),
                                            "action": action.to_array().round(5).tolist(),
                                            "points": len(cloud.points), **names})
