"""Appliances with a hinged door or lid, and three ways an expert moves the part along its arc:

- push it shut (close_fridge, close_microwave, close_laptop_lid, their new instances, close_grill): the
  closed fingertips come down just outside the part's outer face near its free edge and sweep along the
  arc that point follows while the part turns shut, as RLBench's experts do: the hinge decides the
  motion, the gripper only pushes;
- lift a lid open from below (open_laptop_lid, toilet_seat_up): the fingertips slide under its lip or
  tab and sweep up along the arc past upright;
- carry a door open by its handle (open_fridge, open_microwave): grasp the handle and turn the grasp
  pose about the hinge's true axis (hinge_motion), so the hand keeps its hold while the door swings.

The appliance stands at a seeded place and yaw with its part at a seeded angle: the yaw over RLBench's
base_rotation_bounds for the task, the place in a smaller region than RLBench's whole workspace (where the
arm reaches the part), both redrawn until the expert's keyframes have motion plans, as RLBench redraws a
placement whose waypoints it cannot reach. Pushes and lifts keep one hand orientation throughout; only the
carry turns the wrist with the door.
"""

from __future__ import annotations

from abc import abstractmethod
from dataclasses import dataclass
from typing import ClassVar

import numpy as np
import pybullet as pb

from ..sim.assets import link_index, load_urdf
from ..sim.assets.appliances import Appliance, Grip, HingedPanel
from ..sim.transforms import gripper_quat, matrix_from_quat, quat_from_yaw, top_down_quat
from ..sim.world import TABLE_HEIGHT, World
from .base import Task
from .hinge_motion import (arc_angles, arc_keyframes, arc_poses, backed_off, grasp_part, joint_margin_along,
                           place_feasibly, pose_on_link, revolute_axis, rotation_matrices)
from .skills import keyframe, up

CLOSED_TOLERANCE = 0.1  # rad: a part this near its closed angle (0) counts as shut
MAX_PUSH_STEP = np.radians(25.0)  # per keyframe: the chord of a 25 degree arc strays 2.4% of the radius inwards
FINGER_STANDOFF = 0.014  # grasp link to the pushed face: half the closed fingertips' thickness
APPROACH_GAP = 0.03  # extra distance from the face while the fingers come down beside it
CLEARANCE = 0.06  # how far above the push start the collision-checked approach ends


@dataclass(frozen=True)
class HingeFrame:
    """A hinged part's link frame in the world at joint angle `angle`, and turned about its hinge to other angles."""

    origin: np.ndarray  # on the hinge axis
    rotation: np.ndarray
    angle: float
    axis: np.ndarray  # joint axis in the link frame

    @classmethod
    def read(cls, world: World, body: int, joint: int, panel: HingedPanel) -> "HingeFrame":
        origin, quat = world.pose(body, joint)  # PyBullet link index == index of its parent joint
        return cls(origin, matrix_from_quat(quat), world.joint_position(body, joint), np.asarray(panel.axis, float))

    def rotation_at(self, angle: float) -> np.ndarray:
        turn = pb.getQuaternionFromAxisAngle(self.axis.tolist(), float(angle - self.angle))
        return self.rotation @ matrix_from_quat(turn)

    def point(self, angle: float, local) -> np.ndarray:
        return self.origin + self.rotation_at(angle) @ np.asarray(local, dtype=np.float64)

    def direction(self, angle: float, local) -> np.ndarray:
        return self.rotation_at(angle) @ np.asarray(local, dtype=np.float64)


class HingedPartTask(Task):
    """An appliance whose door or lid the robot moves. Each variation's parameter is the `Appliance`;
    subclasses give the placement ranges and the part's starting angle."""

    x_range: ClassVar[tuple[float, float]]  # appliance centre, world x
    y_range: ClassVar[tuple[float, float]] = (-0.12, 0.12)
    max_yaw: ClassVar[float]  # the appliance's yaw is drawn from +-max_yaw (RLBench's base_rotation_bounds)
    initial_angle: ClassVar[tuple[float, float]]  # how far the part starts open, rad

    @property
    def appliance(self) -> Appliance:
        return self.param

    @property
    def part(self) -> str:
        """What the instructions call the moving part: "fridge door", "laptop lid"."""
        return f"{self.appliance.name} {self.appliance.panel.link}"

    # ------------------------------------------------------------------ scene
    def build(self, env, rng):
        world, appliance = env.world, self.appliance

        def load() -> tuple[int, int]:
            xy = (rng.uniform(*self.x_range), rng.uniform(*self.y_range))
            quat = quat_from_yaw(rng.uniform(-self.max_yaw, self.max_yaw))
            body = load_urdf(world, appliance.urdf, (*xy, TABLE_HEIGHT), tuple(quat), fixed=True)
            self.joint = link_index(world, body, appliance.panel.link)  # the expert's dry run needs it
            return body, self.joint

        place_feasibly(env, self, rng, appliance.name, load, self.initial_angle)

    def angle(self, env) -> float:
        """The part's joint angle: 0 shut, positive open."""
        return env.world.joint_position(self.appliance.name, self.joint)

    def is_shut(self, env) -> bool:
        return self.angle(env) < CLOSED_TOLERANCE

    def _objects(self, env) -> dict[str, np.ndarray]:
        """The appliance and its part where they are now (centres of their bounding boxes)."""
        world, name = env.world, self.appliance.name

        def centre(link: int) -> np.ndarray:
            lo, hi = world.aabb(name, link)
            return (lo + hi) / 2

        return {name: centre(-1), self.part: centre(self.joint)}


class ClosePanelTask(HingedPartTask):
    """Push the open part of an appliance shut; subclasses give the push point and the gripper orientation."""

    push_from_hinge: ClassVar[float]  # push point, as a fraction of the part's length from the hinge

    def push_along_hinge(self, panel: HingedPanel) -> float:
        """Push point along the hinge line from the part's middle, metres."""
        return 0.0

    @abstractmethod
    def push_quat(self, frame: HingeFrame) -> np.ndarray:
        """Gripper orientation for the whole sweep from `frame.angle` to shut (one orientation, so the
        wrist does not turn)."""

    def success(self, env):
        return self.is_shut(env)

    def expert(self, env):
        world, panel = env.world, self.appliance.panel
        frame = HingeFrame.read(world, world.bodies[self.appliance.name], self.joint, panel)
        n = max(1, int(np.ceil(frame.angle / MAX_PUSH_STEP)))
        angles = np.linspace(frame.angle, 0.0, n + 1)[1:]
        where = (self.push_from_hinge * panel.length, self.push_along_hinge(panel))
        quat = self.push_quat(frame)
        reach, push = self.plan().steps
        start = frame.point(frame.angle, panel.outer_point(*where, standoff=FINGER_STANDOFF + APPROACH_GAP))
        # Closed fingers come down beside the part (planned around the scene), then sweep it shut.
        yield keyframe(up(start, CLEARANCE), quat, False, reach, self._objects(env))
        yield keyframe(start, quat, False, reach, self._objects(env), ignore_collisions=True)
        contact = panel.outer_point(*where, standoff=FINGER_STANDOFF)
        for angle in angles:
            yield keyframe(frame.point(angle, contact), quat, False, push, self._objects(env), ignore_collisions=True)


class CloseApplianceDoor(ClosePanelTask):
    """A door on a vertical hinge (fridge, microwave), pushed near its top edge by fingers pointing down
    whose hand passes above the door."""

    initial_angle = (np.radians(60.0), np.radians(90.0))
    push_from_hinge = 0.7  # well inside the handle, which sits at the free edge
    top_margin: ClassVar[float] = 0.02  # grasp link below the door's top edge

    def push_along_hinge(self, panel):
        return panel.width / 2 - self.top_margin

    def push_quat(self, frame):
        # fingers along the door at mid-sweep: their thin side faces the door throughout the turn
        span = frame.direction(frame.angle / 2, self.appliance.panel.span)
        return top_down_quat(float(np.arctan2(span[1], span[0])))


class CloseLidTask(ClosePanelTask):
    """A lid on a horizontal hinge at the back (laptop, grill), open past or near upright and pushed down
    from behind by fingers that lean towards the front by more than the lid leans back, so they never
    cross its top edge."""

    finger_tilt: ClassVar[float] = np.radians(20.0)

    def push_quat(self, frame):
        panel = self.appliance.panel
        front = frame.direction(0.0, panel.span)  # from the hinge towards the front, lid shut
        approach = np.cos(self.finger_tilt) * np.array([0.0, 0.0, -1.0]) + np.sin(self.finger_tilt) * front
        # fingers close along the hinge; of its two directions take the one nearer the home pose's (-y),
        # which keeps the wrist joint away from its limits
        hinge = frame.direction(0.0, panel.axis)
        return gripper_quat(approach, hinge if hinge[1] < 0 else -hinge)


class LiftLidTask(HingedPartTask):
    """Lift a shut lid open as a person opens a laptop: the closed fingertips, pointing down towards the
    hinge, slide under the lid's front lip and push it up along its arc past upright, where the lid
    stays open on its own. The hand keeps one orientation, as in the closing pushes. The plan has two
    steps: get under the lip, lift."""

    initial_angle = (0.0, 0.0)
    open_angle: ClassVar[float]
    target_angle: ClassVar[float]
    finger_pitch: ClassVar[float] = np.radians(80.0)  # below the horizontal; flatter is out of reach this low
    lip_clearance: ClassVar[float] = 0.002  # grasp link below the lip's underside, at its edge
    slide_in: ClassVar[float] = 0.03  # the fingertips come down this far in front of the lip, then slide under

    def success(self, env):
        return self.angle(env) > self.open_angle

    def expert(self, env):
        world, panel = env.world, self.appliance.panel
        frame = HingeFrame.read(world, world.bodies[self.appliance.name], self.joint, panel)
        towards_hinge = -frame.direction(frame.angle, panel.span)
        approach = np.cos(self.finger_pitch) * towards_hinge - np.sin(self.finger_pitch) * np.array([0.0, 0.0, 1.0])
        hinge = frame.direction(0.0, panel.axis)
        # fingers close along the hinge; of its two directions the one nearer the home pose's (-y)
        quat = gripper_quat(approach, hinge if hinge[1] < 0 else -hinge)
        under_lip = (np.asarray(panel.centre) + panel.length * np.asarray(panel.span)
                     - self.lip_clearance * np.asarray(panel.outward))
        contact = frame.point(frame.angle, under_lip)
        in_front = contact - self.slide_in * towards_hinge
        reach, lift = self.plan().steps
        yield keyframe(up(in_front, CLEARANCE), quat, False, reach, self._objects(env))
        yield keyframe(in_front, quat, False, reach, self._objects(env), ignore_collisions=True)
        yield keyframe(contact, quat, False, reach, self._objects(env), ignore_collisions=True)
        n = max(1, int(np.ceil((self.target_angle - frame.angle) / MAX_PUSH_STEP)))
        for angle in np.linspace(frame.angle, self.target_angle, n + 1)[1:]:
            yield keyframe(frame.point(angle, under_lip), quat, False, lift, self._objects(env), ignore_collisions=True)


class CarryPartTask(HingedPartTask):
    """Grasp the part's handle (the appliance's `grip`) and carry the part around its hinge to
    `target_angle`. The plan has three steps: reach the handle, grasp it, turn the part."""

    target_angle: ClassVar[float]
    # The approach turned about the closing axis to point this far down: a level approach at the height
    # of these handles would drive the Panda's wrist (joint 6) past its limit.
    grip_tilt: ClassVar[float] = 0.0

    @property
    def grip(self) -> Grip:
        return self.appliance.grip

    def _grip_link(self, env) -> tuple[int, int]:
        world = env.world
        body = world.bodies[self.appliance.name]
        return body, link_index(world, body, self.grip.link)

    def _grasp_in_link(self, env) -> tuple[np.ndarray, np.ndarray]:
        """The grasp (point, quaternion) in the grip link's frame, chosen once from the scene as it is: the
        grip's approach tilted down by `grip_tilt`, and of the two finger rolls about it the one that keeps
        the arm's joints farthest from their limits through the whole turn."""
        world, (body, link) = env.world, self._grip_link(env)
        down = matrix_from_quat(world.pose(body, link)[1]).T @ np.array([0.0, 0.0, -1.0])  # in the link frame
        point, approach, closing = (np.asarray(v, dtype=np.float64) for v in (self.grip.point, self.grip.approach,
                                                                               self.grip.closing))
        if self.grip_tilt:
            approach = max((rotation_matrices(closing, [a])[0] @ approach for a in (self.grip_tilt, -self.grip_tilt)),
                           key=lambda v: float(v @ down))
        rolls = [gripper_quat(approach, sign * closing) for sign in (1.0, -1.0)]
        return point, max(rolls, key=lambda q: self._joint_margin(env, *pose_on_link(world, body, link, point, q)))

    def _joint_margin(self, env, position, quat) -> float:
        """How far the arm's joints stay from their limits (`joint_margin_along`) from the pre-grasp of
        the grasp at (position, quat) through its turn with the part."""
        world = env.world
        axis = revolute_axis(world, world.bodies[self.appliance.name], self.joint)
        turns = np.concatenate([[0.0], arc_angles(self.angle(env), self.target_angle) - self.angle(env)])
        positions, quats = arc_poses(axis, position, quat, turns)
        return joint_margin_along(env.robot, [backed_off(position, quat), *positions], [quat, *quats])

    def _objects(self, env):
        """The appliance, its part and its handle, where they are now."""
        world, (body, link) = env.world, self._grip_link(env)
        origin, quat = world.pose(body, link)
        handle = origin + matrix_from_quat(quat) @ np.asarray(self.grip.point)
        return {**super()._objects(env), f"{self.appliance.name} handle": handle}

    def expert(self, env):
        world, (body, link) = env.world, self._grip_link(env)
        reach, grasp, turn = self.plan().steps
        grasp_in_link = self._grasp_in_link(env)
        yield from grasp_part(*pose_on_link(world, body, link, *grasp_in_link), (reach, grasp), self._objects(env))
        # the turn starts from where the grasp left the part
        held = pose_on_link(world, body, link, *grasp_in_link)
        yield from arc_keyframes(revolute_axis(world, body, self.joint), *held, self.angle(env), self.target_angle,
                                 turn, self._objects(env))


class OpenPartTask(CarryPartTask):
    """Pull a shut part open past `open_angle`."""

    initial_angle = (0.0, 0.0)
    open_angle: ClassVar[float]

    def success(self, env):
        return self.angle(env) > self.open_angle
