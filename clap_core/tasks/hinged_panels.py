"""Shutting an appliance's open door or lid by pushing it (close_fridge, close_microwave, close_laptop_lid).

The appliance stands at a seeded place and yaw with its part open by a seeded angle. The expert closes
the gripper, brings the fingertips just outside the part's outer face near its free edge, and sweeps
them along the arc that point follows while the part turns shut, as RLBench's experts do: the hinge
decides the motion, the gripper only pushes.
"""

from __future__ import annotations

from abc import abstractmethod
from dataclasses import dataclass
from typing import ClassVar

import numpy as np
import pybullet as pb

from ..sim.assets import link_index, load_urdf
from ..sim.assets.appliances import Appliance, HingedPanel
from ..sim.transforms import matrix_from_quat, quat_from_yaw, top_down_quat
from ..sim.world import TABLE_HEIGHT, World
from .base import Task
from .skills import keyframe, up

CLOSED_TOLERANCE = 0.1  # rad: a part this near its closed angle (0) counts as shut
MAX_PUSH_STEP = np.radians(25.0)  # per keyframe: the chord of a 25 degree arc strays 2.4% of the radius inwards
FINGER_STANDOFF = 0.014  # grasp link to the pushed face: half the closed fingertips' thickness
APPROACH_GAP = 0.03  # extra distance from the face while the fingers come down beside it
CLEARANCE = 0.06  # how far above the push start the collision-checked approach ends
ROBOT_CLEARANCE = 0.03  # the appliance keeps this far from the robot at its home pose
PLACEMENT_TRIES = 100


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


class ClosePanelTask(Task):
    """Push the open part (door or lid) of an appliance shut. Each variation's parameter is the
    `Appliance`; subclasses give the placement ranges, the push point and the gripper orientation."""

    x_range: ClassVar[tuple[float, float]]  # appliance centre, world x
    y_range: ClassVar[tuple[float, float]] = (-0.12, 0.12)
    max_yaw: ClassVar[float] = np.radians(20.0)
    initial_angle: ClassVar[tuple[float, float]]  # how far the part starts open, rad
    push_from_hinge: ClassVar[float]  # push point, as a fraction of the part's length from the hinge

    @property
    def appliance(self) -> Appliance:
        return self.param

    @property
    def part(self) -> str:
        """What the instructions call the moving part: "fridge door", "laptop lid"."""
        return f"{self.appliance.name} {self.appliance.panel.link}"

    def push_along_hinge(self, panel: HingedPanel) -> float:
        """Push point along the hinge line from the part's middle, metres."""
        return 0.0

    @abstractmethod
    def push_quat(self, frame: HingeFrame) -> np.ndarray:
        """Gripper orientation for the whole sweep from `frame.angle` to shut (one orientation, so the
        wrist does not turn)."""

    # ------------------------------------------------------------------ scene
    def build(self, env, rng):
        world, appliance = env.world, self.appliance
        # Resample until the open part is clear of the robot's home pose: a door swung out far enough
        # would otherwise rest against the hand.
        for _ in range(PLACEMENT_TRIES):
            xy = (rng.uniform(*self.x_range), rng.uniform(*self.y_range))
            quat = quat_from_yaw(rng.uniform(-self.max_yaw, self.max_yaw))
            body = load_urdf(world, appliance.urdf, (*xy, TABLE_HEIGHT), tuple(quat), fixed=True)
            joint = link_index(world, body, appliance.panel.link)
            pb.resetJointState(body, joint, rng.uniform(*self.initial_angle), physicsClientId=world.client)
            if not pb.getClosestPoints(body, env.robot.id, ROBOT_CLEARANCE, physicsClientId=world.client):
                break
            pb.removeBody(body, physicsClientId=world.client)
        else:
            raise RuntimeError(f"could not place the {appliance.name} clear of the robot")
        world.add(appliance.name, body)
        self.joint = joint

    def success(self, env):
        return env.world.joint_position(self.appliance.name, self.joint) < CLOSED_TOLERANCE

    # ------------------------------------------------------------------ expert
    def _objects(self, env) -> dict[str, np.ndarray]:
        """The appliance and its part where they are now (centres of their bounding boxes)."""
        world, name = env.world, self.appliance.name

        def centre(link: int) -> np.ndarray:
            lo, hi = world.aabb(name, link)
            return (lo + hi) / 2

        return {name: centre(-1), self.part: centre(self.joint)}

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
