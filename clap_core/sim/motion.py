"""Motion planning and execution for keyframe actions.

A keyframe action is reached in three stages, as in RLBench: plan (IK on the grasp link from several
seeds, then a collision-checked joint path, straight line first and RRT-Connect when blocked, or a
straight Cartesian line when the action ignores collisions), execute by position control through the
physics, then actuate the gripper. Failure is a returned status with a reason, never an exception.

Planned moves also leave and approach obstacles in straight lines, as a pick-and-place pipeline's
retreat and approach stages do: an open hand whose goal is beside an obstacle (a grasp) arrives along its
fingers for the last arrival_distance, and a hand beside an obstacle (inside a cupboard, next to what it
just let go of, holding an object that stands on the table) first backs off until it is clear (a held
object straight up) when it has no straight joint line to its goal or arrives straight. A joint-space path
out of or into a narrow space is what RRT-Connect finds worst, and one that only just clears an object
drags or knocks it once executed; a held object also keeps held_margin from everything on the way.
Where neither applies, plans are what they were without these stages.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pybullet as pb

from .action import Action
from .robot import FINGER_JOINTS, HAND_LINK, HOME, SELF_COLLISION_PAIRS, Panda
from .transforms import matrix_from_quat
from .world import World


@dataclass(frozen=True)
class MotionConfig:
    joint_step: float = 0.025  # rad, resolution of collision checking along a joint path
    cartesian_step: float = 0.01  # m, spacing of IK waypoints on a straight Cartesian move
    cartesian_rotation_step: float = 0.1  # rad, the same for the turn of a Cartesian move (a twist in place)
    cartesian_refinements: int = 3  # times a waypoint out of IK's reach is approached in halves
    penetration_tolerance: float = 0.002  # m, contact deeper than this is a collision
    held_margin: float = 0.01  # m: a held object keeps this far from obstacles on a planned path (checked rigidly
    # attached to the hand, it swings wider than planned when the arm lags behind the path)
    rrt_iterations: int = 1500
    rrt_step: float = 0.3  # rad
    max_speed: float = 1.2  # rad/s, executed joint speed
    max_linear_speed: float = 0.3  # m/s, grasp-link speed on straight Cartesian moves (pushes, descents)
    settle_tolerance: float = 2e-3  # rad
    max_settle_steps: int = 240
    ik_seeds: int = 6
    goal_limit_margin: float = 0.3  # rad: a planned move's goal keeps this far inside the joint ranges when it can
    clearance: float = 0.04  # m: a hand (or held object) nearer than this to an obstacle departs and arrives straight
    max_departure: float = 0.25  # m: the longest straight back-off tried
    arrival_distance: float = 0.10  # m: the straight last stretch into a goal beside an obstacle


@dataclass(frozen=True)
class MotionResult:
    ok: bool
    reason: str = ""
    sim_steps: int = 0

    @classmethod
    def failure(cls, reason: str) -> "MotionResult":
        return cls(False, reason)


class MotionPlanner:
    def __init__(self, world: World, robot: Panda, config: MotionConfig = MotionConfig(),
                 rng: np.random.Generator | None = None):
        self.world, self.robot, self.config = world, robot, config
        self.rng = rng if rng is not None else np.random.default_rng(0)

    # ------------------------------------------------------------------ collision checking
    def _obstacles(self) -> list[int]:
        skip = {self.robot.id, self.world.bodies["floor"]}
        if self.robot.attachment is not None:
            skip.add(self.robot.attachment.body)
        n = pb.getNumBodies(physicsClientId=self.world.client)
        return [pb.getBodyUniqueId(i, physicsClientId=self.world.client) for i in range(n)
                if pb.getBodyUniqueId(i, physicsClientId=self.world.client) not in skip]

    def _place_attached(self) -> None:
        att = self.robot.attachment
        if att is None or att.link >= 0:
            return  # articulated parts move with their joint, not checked here
        hand = self.world.com_pose(self.robot.id, HAND_LINK)
        pos, quat = pb.multiplyTransforms(*hand, *att.hand_to_object)
        pb.resetBasePositionAndOrientation(att.body, pos, quat, physicsClientId=self.world.client)

    def in_collision(self, q, obstacles: list[int], held_margin: float | None = None) -> bool:
        """Whether the arm at q, or the object it holds (within held_margin, the config's by default),
        touches an obstacle or the arm itself."""
        self.robot._teleport(q)
        self._place_attached()
        c, tol = self.world.client, -self.config.penetration_tolerance
        movers = [(self.robot.id, range(1, 12), tol)]
        att = self.robot.attachment
        if att is not None and att.link < 0:
            movers.append((att.body, [-1], self.config.held_margin if held_margin is None else held_margin))
        for body, links, limit in movers:
            for obstacle in obstacles:
                standing = obstacle == self.world.bodies["table"] and body == self.robot.id
                checked = range(2, 12) if standing else links  # the base links stand on the table
                # one query for the whole body, its points filtered by link: a query per link costs ten times more
                pts = pb.getClosestPoints(body, obstacle, max(limit, 0.0), physicsClientId=c)
                if any(p[8] < limit and p[3] in checked for p in pts):
                    return True
        for a, b in SELF_COLLISION_PAIRS:
            pts = pb.getClosestPoints(self.robot.id, self.robot.id, 0.0, linkIndexA=a, linkIndexB=b, physicsClientId=c)
            if any(p[8] < tol for p in pts):
                return True
        return False

    def _segment_free(self, a, b, obstacles) -> bool:
        n = max(2, int(np.ceil(np.abs(b - a).max() / self.config.joint_step)) + 1)
        return not any(self.in_collision(a + (b - a) * t, obstacles) for t in np.linspace(0, 1, n)[1:])

    # ------------------------------------------------------------------ planning
    def _seeds(self, start) -> list[np.ndarray]:
        seeds = [np.asarray(start), np.asarray(HOME)]
        lo, hi = self.robot.lower, self.robot.upper
        for _ in range(self.config.ik_seeds - 2):
            seeds.append(np.clip(np.asarray(HOME) + self.rng.normal(0, 0.5, 7), lo, hi))
        return seeds

    def plan(self, action: Action, shortcut: bool = True) -> tuple[list[np.ndarray] | None, str]:
        """A joint path from the current configuration to the action's pose, or None and the reason. Without
        `shortcut`, an RRT-Connect path is left as found: for a feasibility check, which reads only whether
        there is a path and where it ends (the shortcuts' random draws then go untaken)."""
        start = self.robot.joints()
        saved_attached = None
        att = self.robot.attachment
        if att is not None and att.link < 0:
            saved_attached = pb.getBasePositionAndOrientation(att.body, physicsClientId=self.world.client)
        try:
            if action.ignore_collisions:
                return self._plan_cartesian(start, action)
            goal = self.robot.inverse(action.position, action.quaternion, self._seeds(start),
                                      limit_margin=self.config.goal_limit_margin)
            if goal is None:
                return None, "ik_failed: no joint solution reaches the target pose"
            obstacles = self._obstacles()
            if self.in_collision(goal, obstacles):
                return None, "goal_in_collision: the target pose collides with the scene"
            arrival = self._arrival(goal, obstacles)
            if arrival is None and self._segment_free(start, goal, obstacles):
                return [start, goal], ""
            departure = self._departure(start, obstacles)
            # with both stages, each alone is the fallback; the plain plan is the last one
            staged = [(departure, arrival)] if departure is not None or arrival is not None else []
            if departure is not None and arrival is not None:
                staged += [(departure, None), (None, arrival)]
            for head, tail in staged:
                head, tail = head or [start], tail or [goal]
                middle = self._joint_path(head[-1], tail[0], obstacles, shortcut)
                if middle is not None:
                    return head + middle[1:-1] + tail, ""
            path = self._joint_path(start, goal, obstacles, shortcut)
            if path is None:
                return None, "no_path: RRT-Connect found no collision-free path"
            return path, ""
        finally:
            self.robot._teleport(start)
            if saved_attached is not None:
                pb.resetBasePositionAndOrientation(att.body, *saved_attached, physicsClientId=self.world.client)

    def _joint_path(self, start, goal, obstacles, shortcut: bool) -> list[np.ndarray] | None:
        if self._segment_free(start, goal, obstacles):
            return [start, goal]
        path = self._rrt_connect(start, goal, obstacles)
        return path if path is None or not shortcut else self._shortcut(path, obstacles)

    def _near_obstacle(self, obstacles, reach: float) -> bool:
        """Whether the hand, a finger or a held object, at the configuration last teleported to, is within
        `reach` of an obstacle."""
        c = self.world.client
        parts = [(self.robot.id, link) for link in (HAND_LINK, *FINGER_JOINTS)]
        att = self.robot.attachment
        if att is not None and att.link < 0:
            self._place_attached()
            parts.append((att.body, -1))
        return any(pb.getClosestPoints(body, obstacle, reach, linkIndexA=link, physicsClientId=c)
                   for body, link in parts for obstacle in obstacles)

    def _straight(self, q, direction, max_distance: float, obstacles,
                  until_clear: float | None = None) -> list[np.ndarray] | None:
        """Joint configurations moving the grasp link from its pose at q along `direction` at a fixed
        orientation, cartesian_step apart, collision-checked (a held object without the margin: it is
        leaving or reaching its support): until the hand is `until_clear` away from every obstacle, or for
        max_distance when that is None. None when blocked, out of reach or never clear."""
        self.robot._teleport(q)
        pos, quat = self.robot.grasp_pose()
        path, step, touching = [np.asarray(q)], self.config.cartesian_step, -self.config.penetration_tolerance
        for distance in np.arange(step, max_distance + step / 2, step):
            nxt = self.robot.inverse(pos + distance * np.asarray(direction), quat, [path[-1]])
            if nxt is None or np.abs(nxt - path[-1]).max() > 0.5 or self.in_collision(nxt, obstacles, touching):
                return None
            path.append(nxt)
            if until_clear is not None and not self._near_obstacle(obstacles, until_clear):
                return path
        return None if until_clear is not None else path

    def _pointing(self, q) -> np.ndarray:
        """The direction the fingers point in at q."""
        self.robot._teleport(q)
        return matrix_from_quat(self.robot.grasp_pose()[1])[:, 2]

    def _departure(self, start, obstacles) -> list[np.ndarray] | None:
        """A straight back-off from beside an obstacle until the hand and what it holds are clearance
        away: a held object is lifted straight up, an open empty hand backs out along its fingers, else
        horizontally away from where they point (a hand pointing down into a compartment came in level).
        None when the hand is already clear, closed on nothing or on an articulated part, or no direction
        clears it within max_departure."""
        att, cfg = self.robot.attachment, self.config
        if (att is not None and att.link >= 0) or (att is None and not self.robot.gripper_open):
            return None
        self.robot._teleport(start)
        if not self._near_obstacle(obstacles, cfg.clearance):
            return None
        if att is not None:
            directions = [np.array([0.0, 0.0, 1.0])]
        else:
            pointing = self._pointing(start)
            level = np.array([pointing[0], pointing[1], 0.0])
            directions = [-pointing] + ([-level / np.linalg.norm(level)] if np.linalg.norm(level) > 0.1 else [])
        for direction in directions:
            path = self._straight(start, direction, cfg.max_departure, obstacles, until_clear=cfg.clearance)
            if path is not None:
                return path
        return None

    def _arrival(self, goal, obstacles) -> list[np.ndarray] | None:
        """The last stretch into a goal that leaves the open, empty hand beside an obstacle (a grasp): a
        straight line along the fingers from arrival_distance back, collision-checked, ending at the goal.
        None when not needed or not possible."""
        if self.robot.attachment is not None or not self.robot.gripper_open:
            return None
        self.robot._teleport(goal)
        if not self._near_obstacle(obstacles, self.config.clearance):
            return None
        path = self._straight(goal, -self._pointing(goal), self.config.arrival_distance, obstacles)
        return None if path is None else path[::-1]

    def _plan_cartesian(self, start, action: Action):
        pos0, quat0 = self.robot.grasp_pose()
        target = np.asarray(action.position)
        turn = 2 * np.arccos(min(1.0, abs(float(np.dot(quat0, action.quaternion)))))
        n = max(1, int(np.ceil(np.linalg.norm(target - pos0) / self.config.cartesian_step)),
                int(np.ceil(turn / self.config.cartesian_rotation_step)))

        def waypoint(t: float, q: np.ndarray) -> np.ndarray | None:
            return self.robot.inverse(pos0 + (target - pos0) * t, pb.getQuaternionSlerp(quat0, action.quaternion, t), [q])

        path, q = [start], start
        for t0, t1 in zip(np.linspace(0, 1, n + 1)[:-1], np.linspace(0, 1, n + 1)[1:]):
            steps, reason = self._cartesian_steps(waypoint, q, t0, t1, self.config.cartesian_refinements)
            if steps is None:
                return None, reason
            path += steps
            q = steps[-1]
        return path, ""

    def _cartesian_steps(self, waypoint, q, t0: float, t1: float, refinements: int):
        """Joint configurations from q (at t0) to the waypoint at t1. A waypoint that IK cannot reach from
        the last one, or only with a jump, is approached in halves: near a wrist singularity the redundant
        joints turn fast for a small move of the hand, and IK seeded too far away loses them."""
        q1 = waypoint(t1, q)
        if q1 is not None and np.abs(q1 - q).max() <= 0.5:
            return [q1], ""
        if refinements == 0:
            if q1 is None:
                return None, "ik_failed: the straight Cartesian path leaves the reachable space"
            return None, "ik_failed: the straight Cartesian path needs a joint flip"
        middle = (t0 + t1) / 2
        first, reason = self._cartesian_steps(waypoint, q, t0, middle, refinements - 1)
        if first is None:
            return None, reason
        second, reason = self._cartesian_steps(waypoint, first[-1], middle, t1, refinements - 1)
        return (None, reason) if second is None else (first + second, "")

    def _rrt_connect(self, start, goal, obstacles):
        lo, hi, step = self.robot.lower, self.robot.upper, self.config.rrt_step
        trees = [([np.asarray(start)], [-1]), ([np.asarray(goal)], [-1])]

        def nearest(tree, q):
            return int(np.argmin([np.abs(n - q).sum() for n in tree[0]]))

        def extend(tree, q):
            """Grow towards q in steps; returns the index of the last node added (or reached)."""
            i = nearest(tree, q)
            while True:
                cur = tree[0][i]
                d = q - cur
                dist = np.abs(d).max()
                if dist < 1e-9:
                    return i, True
                nxt = q if dist <= step else cur + d * (step / dist)
                if not self._segment_free(cur, nxt, obstacles):
                    return i, False
                tree[0].append(nxt)
                tree[1].append(i)
                i = len(tree[0]) - 1
                if nxt is q:
                    return i, True

        def branch(tree, i):
            out = []
            while i >= 0:
                out.append(tree[0][i])
                i = tree[1][i]
            return out

        for it in range(self.config.rrt_iterations):
            sample = goal if it % 10 == 0 else self.rng.uniform(lo, hi)
            a, b = trees[it % 2], trees[(it + 1) % 2]
            ia, _ = extend(a, sample)
            ib, reached = extend(b, a[0][ia])
            if reached:
                pa, pb_ = branch(a, ia), branch(b, ib)
                path = pa[::-1] + pb_[1:] if a is trees[0] else pb_[::-1] + pa[1:]
                return path
        return None

    def _shortcut(self, path, obstacles, tries: int = 30):
        path = list(path)
        for _ in range(tries):
            if len(path) <= 2:
                break
            i, j = sorted(self.rng.choice(len(path), 2, replace=False))
            if j - i > 1 and self._segment_free(path[i], path[j], obstacles):
                path = path[: i + 1] + path[j:]
        return path

    # ------------------------------------------------------------------ execution
    def execute(self, path: list[np.ndarray], min_segment_steps: int = 1) -> int:
        """Track the path with position control; returns the number of physics steps taken."""
        cfg, world, robot = self.config, self.world, self.robot
        per_step = cfg.max_speed * world.dt
        steps = 0
        for a, b in zip(path[:-1], path[1:]):
            n = max(min_segment_steps, int(np.ceil(np.abs(b - a).max() / per_step)))
            for t in np.linspace(0, 1, n + 1)[1:]:
                robot.hold(a + (b - a) * t)
                world.step()
                steps += 1
        goal = path[-1]
        robot.hold(goal)
        for _ in range(cfg.max_settle_steps):
            if np.abs(robot.joints() - goal).max() < cfg.settle_tolerance and np.abs(robot.joint_velocities()).max() < 0.05:
                break
            world.step()
            steps += 1
        return steps

    def move(self, action: Action) -> MotionResult:
        """Plan, execute and actuate the gripper for one keyframe action."""
        path, reason = self.plan(action)
        if path is None:
            return MotionResult.failure(reason)
        # Cartesian waypoints are at most cartesian_step apart: bound the time per segment so that the hand
        # does not outrun max_linear_speed where the joints barely move (a push then flings the object)
        linear = int(np.ceil(self.config.cartesian_step / (self.config.max_linear_speed * self.world.dt)))
        steps = self.execute(path, linear if action.ignore_collisions else 1)
        self.robot.actuate_gripper(action.gripper_open)
        return MotionResult(True, "", steps)
