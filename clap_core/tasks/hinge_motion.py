"""Keyframes that take a hinged part, carry it around its hinge and let it go: doors, lids, levers, and
their reverse actions.

A part held by the gripper can only move on the circle its revolute joint allows; a straight move
between two distant points of that circle would fight the hinge. These helpers rotate the grasp pose
about the joint's true axis (read from the simulator), so that the gripper keeps its pose relative to
the part while the part turns, and split the turn into chords short enough to stay close to the arc.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Callable

import numpy as np
import pybullet as pb

from ..errors import SceneError
from ..sim.motion import MotionPlanner
from ..sim.robot import HOME
from ..sim.transforms import matrix_from_quat, quat_from_matrix
from ..sim.world import World
from .base import Keyframe, Task
from .skills import Objects, keyframe

# A chord of a 12 degree arc strays from the circle by 0.5% of the radius (1 mm at 20 cm).
MAX_ARC_STEP = np.radians(12.0)
PRE_GRASP_DISTANCE = 0.08  # m back along the approach axis
ROBOT_CLEARANCE = 0.03  # an opened part keeps this far from the robot at its home pose
PLACEMENT_TRIES = 100
# The expert is dry-run with this many planner streams: the first keyframe's IK solution depends on the
# planner's random seeds, and the Cartesian moves after it on that solution, so one lucky stream is not enough.
DRY_RUNS = 2


def place_feasibly(env, task: Task, rng: np.random.Generator, name: str, load: Callable[[], tuple[int, int]],
                   angle_range: tuple[float, float] = (0.0, 0.0),
                   expert_expects_success: Callable[[], bool] | None = None) -> int:
    """A hinged body registered under `name`: `load()` places it (seeded from `rng`) and returns (body,
    joint); the joint is set to a seeded angle in `angle_range`. All of it is drawn again until the part
    is clear of the robot's home pose (an opened part would otherwise rest against it), the expert's own
    check (`expert_expects_success`, if given) passes, and every keyframe of the task's expert has a
    motion plan. RLBench likewise redraws a placement whose waypoints its planner cannot reach; that is
    what makes its wide yaw ranges workable for a fixed-base arm."""
    world = env.world
    for _ in range(PLACEMENT_TRIES):
        body, joint = load()
        pb.resetJointState(body, joint, rng.uniform(*angle_range), physicsClientId=world.client)
        world.add(name, body)
        if (not pb.getClosestPoints(body, env.robot.id, ROBOT_CLEARANCE, physicsClientId=world.client)
                and (expert_expects_success is None or expert_expects_success())
                and all(expert_has_plans(env, task, rng) for _ in range(DRY_RUNS))):
            return body
        world.remove(name)
    raise SceneError(f"could not place the {name} clear of the robot with a feasible expert")


def expert_has_plans(env, task: Task, rng: np.random.Generator) -> bool:
    """Whether each of the expert's keyframes, planned on the scene as it stands, has a motion plan from
    where the one before it ends. Nothing moves: the arm is teleported along the plans and put back. The
    experts that use this plan every keyframe from the part's pose, so the dry run sees their poses."""
    robot = env.robot
    planner = MotionPlanner(env.world, robot, env.config.motion, np.random.default_rng(rng.integers(2**63)))
    start = robot.joints()
    try:
        for kf in task.expert(env):
            path, _ = planner.plan(kf.action)
            if path is None:
                return False
            robot.reset_joints(path[-1])
        return True
    finally:
        robot.reset_joints(start)


@dataclass(frozen=True)
class HingeAxis:
    """A revolute joint's axis in the world frame: a point on it and the unit direction about which
    increasing joint angles turn the child link (right-handed)."""

    point: np.ndarray
    direction: np.ndarray


def revolute_axis(world: World, body: int, joint: int) -> HingeAxis:
    """The current world axis of a revolute joint. PyBullet places a link's URDF frame on its parent
    joint, so the axis passes through the link frame's origin along the joint axis given in that frame."""
    axis_in_link = np.array(pb.getJointInfo(body, joint, physicsClientId=world.client)[13], dtype=np.float64)
    origin, quat = world.pose(body, joint)
    direction = matrix_from_quat(quat) @ axis_in_link
    return HingeAxis(origin, direction / np.linalg.norm(direction))


def pose_on_link(world: World, body: int, link: int, point, quaternion) -> tuple[np.ndarray, np.ndarray]:
    """The world pose of a pose given in a link's URDF frame (e.g. a grasp on a handle), from the link's
    current pose."""
    origin, link_quat = world.pose(body, link)
    rotation = matrix_from_quat(link_quat)
    position = origin + rotation @ np.asarray(point, dtype=np.float64)
    return position, quat_from_matrix(rotation @ matrix_from_quat(quaternion))


def rotation_matrices(direction, angles) -> np.ndarray:
    """(N, 3, 3) rotations by each angle about the unit `direction` (Rodrigues' formula, vectorised)."""
    k = np.asarray(direction, dtype=np.float64)
    skew = np.array([[0.0, -k[2], k[1]], [k[2], 0.0, -k[0]], [-k[1], k[0], 0.0]])
    a = np.asarray(angles, dtype=np.float64)[:, None, None]
    return np.eye(3) + np.sin(a) * skew + (1.0 - np.cos(a)) * (skew @ skew)


def arc_poses(axis: HingeAxis, position, quaternion, angles) -> tuple[np.ndarray, np.ndarray]:
    """The pose (position, quaternion xyzw) turned about `axis` by each of `angles`: positions (N, 3) and
    quaternions (N, 4)."""
    rotations = rotation_matrices(axis.direction, angles)
    positions = axis.point + (rotations @ (np.asarray(position, dtype=np.float64) - axis.point))
    orientations = rotations @ matrix_from_quat(quaternion)
    return positions, np.stack([quat_from_matrix(m) for m in orientations])


def arc_angles(start: float, stop: float, max_step: float = MAX_ARC_STEP) -> np.ndarray:
    """Evenly spaced joint angles after `start` up to and including `stop`, at most `max_step` apart."""
    n = max(1, int(np.ceil(abs(stop - start) / max_step)))
    return np.linspace(start, stop, n + 1)[1:]


def arc_keyframes(axis: HingeAxis, position, quaternion, start: float, stop: float, step: str,
                  objects: Objects, max_step: float = MAX_ARC_STEP, subtask: int = 0) -> list[Keyframe]:
    """Closed-gripper keyframes that carry a grasp at (position, quaternion), taken while the joint was at
    `start`, around `axis` until the joint is at `stop`. They ignore collisions: the held part is meant to
    touch the gripper, and its path is fixed by the hinge."""
    positions, quaternions = arc_poses(axis, position, quaternion, arc_angles(start, stop, max_step) - start)
    return carry_keyframes(positions, quaternions, step, objects, subtask)


def carry_keyframes(positions, quaternions, step: str, objects: Objects, subtask: int = 0) -> list[Keyframe]:
    """Closed-gripper, collision-ignoring keyframes through grasp poses that a held part's hinges fix."""
    return [keyframe(p, q, False, step, objects, ignore_collisions=True, subtask=subtask)
            for p, q in zip(positions, quaternions)]


def joint_margin_along(robot, positions, quaternions, first: np.ndarray | None = None) -> float:
    """The least distance (rad) of any arm joint from its limits along a sequence of grasp poses, or -inf
    where the arm cannot follow. IK runs as the motion planner will: the first pose from the current and
    home configurations (or `first`, the configuration a planner chose for it), then each seeded only from
    the one before, as a Cartesian move tracks it."""
    seeds, margin = [robot.joints(), np.asarray(HOME)], np.inf
    for i, (p, qt) in enumerate(zip(positions, quaternions)):
        q = first if i == 0 and first is not None else robot.inverse(p, qt, seeds)
        if q is None:
            return -np.inf
        margin = min(margin, float(np.min(np.minimum(q - robot.lower, robot.upper - q))))
        seeds = [q]
    return margin


def backed_off(position, quaternion, distance: float = PRE_GRASP_DISTANCE) -> np.ndarray:
    """The grasp position moved `distance` back along the gripper's approach axis (its z axis)."""
    return np.asarray(position, dtype=np.float64) - distance * matrix_from_quat(quaternion)[:, 2]


def grasp_reachable(env, position, quaternion, pre_grasp: float = PRE_GRASP_DISTANCE) -> bool:
    """Whether the arm has joint solutions for a grasp and its pre-grasp (collisions aside)."""
    seeds = [env.robot.joints(), np.asarray(HOME)]
    return all(env.robot.inverse(p, quaternion, seeds) is not None
               for p in (position, backed_off(position, quaternion, pre_grasp)))


def grasp_part(position, quaternion, steps: tuple[str, str], objects: Objects,
               pre_grasp: float = PRE_GRASP_DISTANCE, subtask: int = 0) -> list[Keyframe]:
    """Reach a pre-grasp back along the gripper's approach axis (collision-checked), then move straight in
    and close on the part (a handle, a tab) so that the contact-validated attachment holds it."""
    reach, grasp = steps
    return [
        keyframe(backed_off(position, quaternion, pre_grasp), quaternion, True, reach, objects, subtask=subtask),
        keyframe(position, quaternion, False, grasp, objects, ignore_collisions=True, subtask=subtask),
    ]


def release_part(position, quaternion, step: str, objects: Objects, retreat: float = PRE_GRASP_DISTANCE,
                 subtask: int = 0) -> list[Keyframe]:
    """Open the gripper where it holds the part, then back straight off along the approach axis: the
    reverse of `grasp_part`, so that the fingers leave the part without dragging it."""
    return [
        keyframe(position, quaternion, True, step, objects, ignore_collisions=True, subtask=subtask),
        keyframe(backed_off(position, quaternion, retreat), quaternion, True, step, objects, ignore_collisions=True,
                 subtask=subtask),
    ]
