"""Every variation as a gymnasium environment, on `TaskEnv`: importing this module registers all 92.

    import gymnasium
    import clap_core.tasks.gym_env  # or gymnasium.make("clap_core.tasks.gym_env:clap/open_drawer-0")
    env = gymnasium.make("clap/open_drawer-0", image_size=128)
    observation, info = env.reset(seed=200_000)  # a GemBench scene seed: test seed 200, episode 0
    observation, reward, terminated, truncated, info = env.step(env.action_space.sample())

gymnasium's ids cannot hold GemBench's "+" (its grammar is `[namespace/]name[-vN]`, the name in [\\w:.-]),
so variation `open_drawer+0` is registered as `clap/open_drawer-0`; `gym_id` converts. (gymnasium >= 1.0
no longer loads environments from package entry points, so importing this module is the registration.)

A step is one keyframe action executed by the motion planner, as in `clap evaluate`: `terminated` when the
task succeeds (reward 1) or, as GemBench's protocol scores it, when the motion planner fails
(`end_on_motion_failure`, the default; otherwise the arm stays where it was and the episode goes on);
`truncated` after `max_steps` actions (GemBench: 25). `reset(seed=s)` builds scene seed `s` exactly as
`clap collect` and `clap evaluate` do (`reset()` draws the next scene seed from the environment's generator).
"""

from __future__ import annotations

import gymnasium
import numpy as np
from gymnasium import spaces

from ..geometry import ViewGeometry, fuse_observation, render_views, stack_frames
from ..sim.action import Action
from ..sim.cameras import FAR, VIDEO_CAMERA, CameraConfig, Cameras
from ..sim.motion import MotionResult
from ..sim.world import SCENE_BOUNDS
from .env import EnvConfig, TaskEnv
from .registry import all_variations, resolve

NAMESPACE = "clap"
GEMBENCH_STEPS = 25
# metres: every camera, the gripper and everything the cameras see lie within the far plane of the origin
WORLD_LIMIT = FAR
SCENE_LOW, SCENE_HIGH = (np.asarray(corner, np.float64) for corner in SCENE_BOUNDS)  # normalised_actions' -1 and 1


def gym_id(variation: str) -> str:
    """gymnasium's id of a variation: `open_drawer+0` -> `clap/open_drawer-0`."""
    return f"{NAMESPACE}/{variation.replace('+', '-')}"


def _box(low, high, shape, dtype=np.float32) -> spaces.Box:
    return spaces.Box(np.broadcast_to(np.asarray(low, dtype), shape), np.broadcast_to(np.asarray(high, dtype), shape),
                      shape, dtype)


class ClapGymEnv(gymnasium.Env):
    """One variation behind gymnasium's API.

    Observation (a Dict; the camera arrays in the layout episodes store, cameras `front, left_shoulder,
    right_shoulder, wrist` along the first axis, so `clap_core.geometry.fuse_observation(obs)` fuses it):
    rgb (4,H,W,3) uint8, depth (4,H,W) metres, intrinsics (4,3,3), extrinsics camera-to-world (4,4,4, OpenCV
    axes), gripper_pose (7: xyz + quaternion xyzw), gripper_open (0/1), joints (7 arm angles, radians); with
    `view_size`, also the fused cloud's three canonical views (top, front, side) as views_rgb (3,R,R,3) uint8
    and views_depth (3,R,R) metres from the cube's face.
    Action (a Dict, the project's keyframe action): position (3, world metres, inside the scene cube; with
    `normalised_actions`, in [-1, 1] over the scene cube's extent, as learning libraries expect of a Box),
    quaternion (4, xyzw, normalised on use), gripper_open (0/1), ignore_collisions (0/1).
    Info: variation, scene_seed, instruction, plan (the task's sub-tasks of step instructions), success,
    steps, and after a step motion: {ok, reason} (the motion planner's status: `ik_failed`, `no_path`, ...).
    """

    metadata = {"render_modes": ["rgb_array"], "render_fps": 2}  # a frame per keyframe step, not per simulated second

    def __init__(self, variation: str, image_size: int = CameraConfig.image_size, max_steps: int = GEMBENCH_STEPS,
                 end_on_motion_failure: bool = True, view_size: int | None = None, render_mode: str | None = None,
                 normalised_actions: bool = False):
        if render_mode is not None and render_mode not in self.metadata["render_modes"]:
            raise ValueError(f"render_mode must be one of {self.metadata['render_modes']} or None, got {render_mode!r}")
        # the TaskEnv underneath: its task, world and robot (e.g. for the scripted expert)
        self.task_env = TaskEnv(resolve(variation), EnvConfig(cameras=CameraConfig(image_size)))
        self.max_steps, self.end_on_motion_failure, self.render_mode = max_steps, end_on_motion_failure, render_mode
        self.normalised_actions = normalised_actions
        self.geometry = ViewGeometry(resolution=view_size) if view_size else None
        cams, size = len(self.task_env.config.cameras.names), image_size
        observation = {
            "rgb": _box(0, 255, (cams, size, size, 3), np.uint8),
            "depth": _box(0, FAR, (cams, size, size)),
            # a focal length past 4 image widths would be a field of view under 14 degrees (these have 40 and 60)
            "intrinsics": _box(0, 4 * size, (cams, 3, 3)),
            "extrinsics": _box(-WORLD_LIMIT, WORLD_LIMIT, (cams, 4, 4)),
            "gripper_pose": _box([-WORLD_LIMIT] * 3 + [-1] * 4, [WORLD_LIMIT] * 3 + [1] * 4, (7,)),
            "gripper_open": spaces.Discrete(2),
            "joints": _box(-2 * np.pi, 2 * np.pi, (7,)),
        }
        if self.geometry is not None:
            r, views = view_size, len(self.geometry.views)
            observation["views_rgb"] = _box(0, 255, (views, r, r, 3), np.uint8)
            observation["views_depth"] = _box(0, float(np.max(self.geometry.upper - self.geometry.lower)), (views, r, r))
        self.observation_space = spaces.Dict(observation)
        self.action_space = spaces.Dict({
            "position": _box(-1, 1, (3,)) if normalised_actions else _box(SCENE_BOUNDS[0], SCENE_BOUNDS[1], (3,)),
            "quaternion": _box(-1, 1, (4,)),
            "gripper_open": spaces.Discrete(2),
            "ignore_collisions": spaces.Discrete(2),
        })
        self._steps = 0

    def reset(self, *, seed: int | None = None, options: dict | None = None):
        super().reset(seed=seed)
        scene_seed = seed if seed is not None else int(self.np_random.integers(2**31))
        self.task_env.reset(scene_seed)
        self._steps = 0
        return self._observation(), self._info()

    def step(self, action):
        result = self.task_env.step(action if isinstance(action, Action) else self.to_action(action))
        self._steps += 1
        success = self.task_env.success()
        terminated = success or (not result.ok and self.end_on_motion_failure)
        truncated = not terminated and self._steps >= self.max_steps
        return self._observation(), float(success), terminated, truncated, self._info(result, success)

    def to_action(self, action: dict) -> Action:
        """A sample of the action space as an Action; ValueError naming the field that is not one."""
        if not isinstance(action, dict) or set(action) != {"position", "quaternion", "gripper_open", "ignore_collisions"}:
            raise ValueError("an action is a dict of position, quaternion, gripper_open and ignore_collisions, "
                             f"got {action!r}")
        for flag in ("gripper_open", "ignore_collisions"):
            value = np.asarray(action[flag])
            if value.shape != () or value.item() not in (0, 1):
                raise ValueError(f"the action's {flag} is 0 or 1, got {action[flag]!r}")
        position = np.asarray(action["position"], dtype=np.float64)
        if self.normalised_actions:
            position = SCENE_LOW + (position + 1) / 2 * (SCENE_HIGH - SCENE_LOW)
        return Action(position, np.asarray(action["quaternion"], dtype=np.float64),
                      int(action["gripper_open"]) == 1, int(action["ignore_collisions"]) == 1)

    def from_action(self, action: Action) -> dict:
        """An Action (e.g. the scripted expert's) as a sample of the action space."""
        position = np.asarray(action.position, dtype=np.float64)
        if self.normalised_actions:
            position = 2 * (position - SCENE_LOW) / (SCENE_HIGH - SCENE_LOW) - 1
        return {"position": position.astype(np.float32),
                "quaternion": np.asarray(action.quaternion, dtype=np.float32),
                "gripper_open": int(action.gripper_open), "ignore_collisions": int(action.ignore_collisions)}

    def _observation(self) -> dict:
        seen = self.task_env.observe()
        cameras = stack_frames(seen.frames)
        observation = {
            "rgb": cameras["rgb"], "depth": cameras["depth"].astype(np.float32),
            "intrinsics": cameras["intrinsics"].astype(np.float32), "extrinsics": cameras["extrinsics"].astype(np.float32),
            "gripper_pose": np.concatenate([seen.gripper_position, seen.gripper_quaternion]).astype(np.float32),
            "gripper_open": int(seen.gripper_open),
            "joints": seen.joints.astype(np.float32),
        }
        if self.geometry is not None:
            cloud = fuse_observation(cameras, bounds=None)  # the views crop to their own box
            views = render_views(cloud.points, cloud.colors, self.geometry)
            observation["views_rgb"] = (views.rgb.permute(0, 2, 3, 1) * 255).round().byte().numpy()
            observation["views_depth"] = views.depth.numpy().astype(np.float32)
        return observation

    def _info(self, motion: MotionResult | None = None, success: bool | None = None) -> dict:
        info = {"variation": self.task_env.task.id, "scene_seed": self.task_env.seed, "instruction": self.task_env.instruction,
                "plan": self.task_env.task.plan().to_json(), "steps": self._steps,
                "success": self.task_env.success() if success is None else success}
        if motion is not None:
            info["motion"] = {"ok": motion.ok, "reason": motion.reason}
        return info

    def render(self):
        if self.render_mode != "rgb_array":
            return None
        size = self.task_env.config.cameras.image_size
        return Cameras(self.task_env.world, self.task_env.robot.id, CameraConfig(size, (VIDEO_CAMERA,))).render(VIDEO_CAMERA).rgb

    def close(self):
        self.task_env.close()


def register_all() -> list[str]:
    """Register every variation (again only where missing); returns the ids."""
    ids = []
    for variation in all_variations():
        ids.append(gym_id(variation))
        if ids[-1] not in gymnasium.registry:
            # the benchmark's step limit in the spec, as wrappers and trainers read it (make(..., max_episode_steps=N)
            # with max_steps=N changes both)
            gymnasium.register(ids[-1], entry_point=f"{__name__}:ClapGymEnv", kwargs={"variation": variation},
                               max_episode_steps=GEMBENCH_STEPS)
    return ids


register_all()
