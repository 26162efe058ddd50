"""The Franka Panda of pybullet_data: arm joints, symmetric gripper, forward/inverse kinematics and grasping."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pybullet as pb

from .world import TABLE_HEIGHT, World

ARM_JOINTS = tuple(range(7))
FINGER_JOINTS = (9, 10)
HAND_LINK = 8
GRASP_LINK = 11  # panda_grasptarget, between the fingertips: actions are poses of this link
# Link pairs (-1: the base, panda_link0) that can meet when the arm folds on itself: the hand and fingers
# against the base, shoulder and upper arm, the last two arm links against the base and shoulder. The
# simulation does not collide a body with itself, so the planner checks these.
SELF_COLLISION_PAIRS = (tuple((hand, link) for hand in (8, 9, 10) for link in (-1, 0, 1, 2, 3))
                        + tuple((6, link) for link in (-1, 0, 1, 2)) + tuple((5, link) for link in (-1, 0, 1)))
FINGER_OPEN = 0.04
BASE_POSITION = (-0.30, 0.0, TABLE_HEIGHT)
HOME = (0.0, -0.35, 0.0, -2.3, 0.0, 1.95, 0.785)
# A top-down grasp with the fingers along y: the home orientation of the grasp link.
TOP_DOWN = (1.0, 0.0, 0.0, 0.0)


@dataclass
class Attachment:
    """A grasped object held by a fixed constraint after both fingers were seen touching it (as RLBench does)."""

    body: int
    link: int
    constraint: int
    hand_to_object: tuple  # (position, quaternion) of the object's centre-of-mass frame in the hand's


class Panda:
    def __init__(self, world: World):
        self.world = world
        c = world.client
        self.id = pb.loadURDF("franka_panda/panda.urdf", BASE_POSITION, useFixedBase=True, physicsClientId=c)
        world.add("robot", self.id)
        info = [pb.getJointInfo(self.id, j, physicsClientId=c) for j in ARM_JOINTS]
        self.lower = np.array([i[8] for i in info])
        self.upper = np.array([i[9] for i in info])
        self.max_force = np.array([i[10] for i in info])
        self.max_velocity = np.array([i[11] for i in info])
        # Gear constraint keeps the two fingers symmetric.
        gear = pb.createConstraint(self.id, FINGER_JOINTS[0], self.id, FINGER_JOINTS[1], pb.JOINT_GEAR,
                                   (1, 0, 0), (0, 0, 0), (0, 0, 0), physicsClientId=c)
        pb.changeConstraint(gear, gearRatio=-1, erp=0.1, maxForce=50, physicsClientId=c)
        for link in (*FINGER_JOINTS,):
            pb.changeDynamics(self.id, link, lateralFriction=1.5, spinningFriction=0.01, physicsClientId=c)
        self.attachment: Attachment | None = None
        self.gripper_open = True
        self.reset_joints(HOME, FINGER_OPEN)

    # ------------------------------------------------------------------ state
    def reset_joints(self, q, finger: float | None = None) -> None:
        """Teleport the arm (no physics): used for resets and collision checking."""
        c = self.world.client
        for j, v in zip(ARM_JOINTS, q):
            pb.resetJointState(self.id, j, float(v), physicsClientId=c)
        if finger is not None:
            for j in FINGER_JOINTS:
                pb.resetJointState(self.id, j, finger, physicsClientId=c)
        self.hold(q)
        if finger is not None:
            self._drive_fingers(finger)

    def joints(self) -> np.ndarray:
        states = pb.getJointStates(self.id, ARM_JOINTS, physicsClientId=self.world.client)
        return np.array([s[0] for s in states])

    def joint_velocities(self) -> np.ndarray:
        states = pb.getJointStates(self.id, ARM_JOINTS, physicsClientId=self.world.client)
        return np.array([s[1] for s in states])

    def finger_width(self) -> float:
        states = pb.getJointStates(self.id, FINGER_JOINTS, physicsClientId=self.world.client)
        return float(states[0][0] + states[1][0])

    def grasp_pose(self) -> tuple[np.ndarray, np.ndarray]:
        return self.world.pose(self.id, GRASP_LINK)

    def hold(self, q) -> None:
        pb.setJointMotorControlArray(self.id, ARM_JOINTS, pb.POSITION_CONTROL, targetPositions=list(q),
                                     forces=list(self.max_force), positionGains=[0.3] * 7,
                                     physicsClientId=self.world.client)

    def _drive_fingers(self, width_each: float, force: float = 40.0) -> None:
        pb.setJointMotorControlArray(self.id, FINGER_JOINTS, pb.POSITION_CONTROL,
                                     targetPositions=[width_each] * 2, forces=[force] * 2,
                                     physicsClientId=self.world.client)

    # ------------------------------------------------------------------ kinematics
    def forward(self, q) -> tuple[np.ndarray, np.ndarray]:
        """Grasp-link pose at joint configuration q (restores the current configuration)."""
        saved = self.joints()
        self._teleport(q)
        pose = self.grasp_pose()
        self._teleport(saved)
        return pose

    def _teleport(self, q) -> None:
        c = self.world.client
        for j, v in zip(ARM_JOINTS, q):
            pb.resetJointState(self.id, j, float(v), physicsClientId=c)

    def inverse(self, position, quaternion, seeds, tol_pos: float = 2e-3, tol_rot: float = 0.02,
                limit_margin: float = 0.0):
        """IK on the grasp link from several seeds; returns the solution closest to the first seed among
        those at least `limit_margin` (rad) inside every joint's range if any, or None."""
        c = self.world.client
        saved = self.joints()
        solutions = []
        # A contact can press the fingers a little past their limits; PyBullet's null-space IK fails unless
        # the limits it is given contain the fingers' current positions.
        fingers = [pb.getJointState(self.id, j, physicsClientId=c)[0] for j in FINGER_JOINTS]
        finger_lower = [min(0.0, f) for f in fingers]
        finger_upper = [max(FINGER_OPEN, f) for f in fingers]
        ranges = list(self.upper - self.lower) + [u - l for l, u in zip(finger_lower, finger_upper)]
        for seed in seeds:
            self._teleport(seed)
            q = np.array(seed, dtype=np.float64)
            for _ in range(4):  # re-seed PyBullet's damped least squares from its own answer
                sol = pb.calculateInverseKinematics(
                    self.id, GRASP_LINK, list(position), list(quaternion),
                    lowerLimits=list(self.lower) + finger_lower, upperLimits=list(self.upper) + finger_upper,
                    jointRanges=ranges, restPoses=list(q) + [FINGER_OPEN, FINGER_OPEN],
                    maxNumIterations=200, residualThreshold=1e-5, physicsClientId=c,
                )
                q = np.clip(np.array(sol[:7]), self.lower, self.upper)
                self._teleport(q)
                pos, quat = self.grasp_pose()
                err_pos, err_rot = _pose_error(pos, quat, position, quaternion)
                if err_pos < tol_pos and err_rot < tol_rot:
                    solutions.append(q)
                    break
        self._teleport(saved)
        if not solutions:
            return None
        # A solution at the edge of a joint's range leaves no room for the next move (a straight push from
        # there can run into the limit), so one with room is preferred when the seeds found one.
        roomy = [s for s in solutions if np.minimum(s - self.lower, self.upper - s).min() >= limit_margin]
        ref = np.asarray(seeds[0])
        return min(roomy or solutions, key=lambda s: float(np.abs(s - ref).sum()))

    # ------------------------------------------------------------------ grasping
    def finger_contacts(self) -> set[tuple[int, int]]:
        """(body, link) pairs touched by both fingers."""
        c = self.world.client
        touched = []
        for finger in FINGER_JOINTS:
            pts = pb.getContactPoints(bodyA=self.id, linkIndexA=finger, physicsClientId=c)
            touched.append({(p[2], p[4]) for p in pts if p[2] != self.id})
        return touched[0] & touched[1]

    def attach(self, body: int, link: int) -> None:
        c = self.world.client
        hand_pos, hand_quat = self.world.com_pose(self.id, HAND_LINK)
        obj_pos, obj_quat = self.world.com_pose(body, link)
        rel_pos, rel_quat = pb.multiplyTransforms(*pb.invertTransform(hand_pos, hand_quat), obj_pos, obj_quat)
        cid = pb.createConstraint(self.id, HAND_LINK, body, link, pb.JOINT_FIXED, (0, 0, 0), rel_pos, (0, 0, 0),
                                  rel_quat, physicsClientId=c)
        pb.changeConstraint(cid, maxForce=200, physicsClientId=c)
        self.attachment = Attachment(body, link, cid, (rel_pos, rel_quat))

    def release(self) -> None:
        if self.attachment is not None:
            pb.removeConstraint(self.attachment.constraint, physicsClientId=self.world.client)
            self.attachment = None

    def actuate_gripper(self, open_: bool, max_steps: int = 120) -> None:
        """Open or close through the physics; on closing, attach what both fingers touch."""
        if open_ == self.gripper_open:
            return
        self.gripper_open = open_
        if open_:
            self.release()
            self._drive_fingers(FINGER_OPEN)
            self._wait_fingers(max_steps)
            return
        self._drive_fingers(0.0)
        self._wait_fingers(max_steps)
        contacts = sorted(self.finger_contacts())
        if contacts:
            self.attach(*contacts[0])
            # hold the width at contact: squeezing further would fight the attachment
            self._drive_fingers(self.finger_width() / 2, force=10.0)

    def _wait_fingers(self, max_steps: int) -> None:
        previous = self.finger_width()
        for i in range(max_steps):
            self.world.step()
            width = self.finger_width()
            if i > 10 and abs(width - previous) < 2e-5:
                break
            previous = width


def _pose_error(pos, quat, target_pos, target_quat) -> tuple[float, float]:
    dp = float(np.linalg.norm(np.asarray(pos) - np.asarray(target_pos)))
    dot = abs(float(np.dot(quat, target_quat) / np.linalg.norm(target_quat)))
    return dp, 2 * float(np.arccos(min(1.0, dot)))
