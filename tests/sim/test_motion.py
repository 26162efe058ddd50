import numpy as np
import pytest

from clap_core.sim.action import Action
from clap_core.sim.assets import load_urdf
from clap_core.sim.assets.objects import block_urdf
from clap_core.sim.assets.shelves import CUPBOARD, ShelfUnit
from clap_core.sim.motion import MotionPlanner
from clap_core.sim.robot import HOME, Panda
from clap_core.sim.transforms import gripper_quat, top_down_quat
from clap_core.sim.world import TABLE_HEIGHT, World


@pytest.fixture
def sim():
    world = World()
    robot = Panda(world)
    world.settle()
    yield world, robot, MotionPlanner(world, robot, rng=np.random.default_rng(0))
    world.close()


def test_reaches_pose_within_a_few_millimetres(sim):
    world, robot, planner = sim
    target = (0.35, -0.15, TABLE_HEIGHT + 0.15)
    assert planner.move(Action(target, top_down_quat(0.3), True)).ok
    pos, quat = robot.grasp_pose()
    assert np.linalg.norm(pos - target) < 0.004
    assert abs(abs(np.dot(quat, top_down_quat(0.3))) - 1) < 1e-3


def test_unreachable_pose_is_a_status_not_an_exception(sim):
    _, _, planner = sim
    result = planner.move(Action((2.0, 0.0, 1.0), top_down_quat(0.0), True))
    assert not result.ok and result.reason.startswith("ik_failed")


def test_goal_inside_an_obstacle_is_refused(sim):
    world, _, planner = sim
    load_urdf(world, block_urdf((0.2, 0.2, 0.2), (0, 0, 1, 1)), (0.35, 0.0, TABLE_HEIGHT + 0.1), fixed=True)
    result = planner.move(Action((0.35, 0.0, TABLE_HEIGHT + 0.1), top_down_quat(0.0), True))
    assert not result.ok and result.reason.startswith("goal_in_collision")


def test_the_arm_folded_onto_itself_is_a_collision(sim):
    """PyBullet does not collide the robot with itself, so the planner must: the hand pressed into the
    shoulder is refused even with no obstacle around; the home pose is free."""
    _, _, planner = sim
    assert planner.in_collision(np.array([0.0, -1.7, 0.0, -3.0, 0.0, 0.5, 0.785]), obstacles=[])
    assert planner.in_collision(np.array([0.0, -0.35, 2.8, -2.9, 2.8, 3.6, 0.785]), obstacles=[])
    assert not planner.in_collision(np.array(HOME), obstacles=[])


def test_plans_around_a_wall(sim):
    """The straight joint path is blocked by a wall; RRT-Connect finds a collision-free way round."""
    world, robot, planner = sim
    start = (0.35, 0.25, TABLE_HEIGHT + 0.12)
    goal = (0.35, -0.25, TABLE_HEIGHT + 0.12)
    assert planner.move(Action(start, top_down_quat(0.0), True)).ok
    load_urdf(world, block_urdf((0.5, 0.03, 0.35), (0, 0, 1, 1)), (0.3, 0.0, TABLE_HEIGHT + 0.175), fixed=True)
    path, reason = planner.plan(Action(goal, top_down_quat(0.0), True))
    assert path is not None, reason
    assert len(path) > 2
    obstacles = planner._obstacles()
    dense = [a + (b - a) * t for a, b in zip(path[:-1], path[1:]) for t in np.linspace(0, 1, 20)]
    assert not any(planner.in_collision(q, obstacles) for q in dense)
    robot._teleport(path[0])


def test_grasp_holds_block_through_contact_attachment(sim):
    world, robot, planner = sim
    block = load_urdf(world, block_urdf((0.04, 0.04, 0.04), (1, 0, 0, 1)), (0.3, 0.0, TABLE_HEIGHT + 0.02))
    world.settle()
    quat = top_down_quat(np.pi / 2)
    assert planner.move(Action((0.3, 0.0, TABLE_HEIGHT + 0.12), quat, True)).ok
    assert planner.move(Action((0.3, 0.0, TABLE_HEIGHT + 0.02), quat, False, ignore_collisions=True)).ok
    assert robot.attachment is not None and robot.attachment.body == block
    left, right = (world.joint_position(robot.id, j) for j in (9, 10))
    assert abs(left - right) < 1e-3  # the gear constraint keeps the fingers symmetric
    assert abs(robot.finger_width() - 0.04) < 0.004  # they stopped on the 4 cm block
    assert planner.move(Action((0.3, 0.0, TABLE_HEIGHT + 0.25), quat, False, ignore_collisions=True)).ok
    assert world.pose(block)[0][2] > TABLE_HEIGHT + 0.2
    assert planner.move(Action((0.3, 0.0, TABLE_HEIGHT + 0.25), quat, True)).ok  # open: it falls
    world.settle(240)
    assert world.pose(block)[0][2] < TABLE_HEIGHT + 0.05


def test_closing_on_nothing_attaches_nothing(sim):
    _, robot, planner = sim
    assert planner.move(Action((0.3, 0.0, TABLE_HEIGHT + 0.2), top_down_quat(0.0), False)).ok
    assert robot.attachment is None and robot.finger_width() < 0.005


def _hand_positions(robot, path) -> np.ndarray:
    start = robot.joints()
    positions = []
    for q in path:
        robot._teleport(q)
        positions.append(robot.grasp_pose()[0])
    robot._teleport(start)
    return np.array(positions)


def _off_line(points) -> float:
    """How far (m) the points stray from the straight line through the first and the last."""
    direction = (points[-1] - points[0]) / np.linalg.norm(points[-1] - points[0])
    offsets = points - points[0]
    return float(np.linalg.norm(offsets - np.outer(offsets @ direction, direction), axis=1).max())


def test_a_move_with_room_to_spare_is_the_straight_joint_line(sim):
    """Where neither start nor goal is beside an obstacle, a plan is the two-point joint line it always was."""
    _, robot, planner = sim
    path, reason = planner.plan(Action((0.35, 0.15, TABLE_HEIGHT + 0.2), top_down_quat(0.2), True))
    assert path is not None, reason
    assert len(path) == 2 and np.array_equal(path[0], robot.joints())


def test_pick_and_shelve_with_planned_moves_leaves_and_approaches_in_straight_lines(sim):
    """A planned move to a grasp around a block arrives straight down along the fingers and leaves it where it
    stood; the carry lifts it straight up first; pushed into a cupboard and let go, the next planned move
    backs the open hand out in a straight line before anything else, and the block stays where it was put."""
    world, robot, planner = sim
    cfg = planner.config
    unit = ShelfUnit(world, CUPBOARD, (0.62, 0.0), 0.0, "cupboard")
    block = load_urdf(world, block_urdf((0.04, 0.04, 0.08), (1, 0, 0, 1)), (0.25, 0.1, TABLE_HEIGHT + 0.04))
    world.add("block", block)
    world.settle()
    grasp = Action((0.25, 0.1, TABLE_HEIGHT + 0.06), top_down_quat(np.pi / 2), False)

    path, reason = planner.plan(grasp)
    assert path is not None, reason
    arrival = _hand_positions(robot, path)[-int(round(cfg.arrival_distance / cfg.cartesian_step)) - 1:]
    assert _off_line(arrival) < 0.003 and np.abs(arrival[:, :2] - arrival[-1, :2]).max() < 0.004  # straight down
    assert arrival[0, 2] - arrival[-1, 2] == pytest.approx(cfg.arrival_distance, abs=0.004)
    stood = world.pose(block)[0]
    assert planner.move(grasp).ok and robot.attachment is not None and robot.attachment.body == block
    assert np.linalg.norm(world.pose(block)[0] - stood) < 0.005

    approach = np.cos(np.pi / 4) * unit.inward - np.sin(np.pi / 4) * np.array([0.0, 0.0, 1.0])
    quat = gripper_quat(approach, unit.lateral)
    inside = unit.compartment_centre(0) + np.array([0.0, 0.0, 0.02])
    outside = inside - 0.2 * unit.inward
    path, reason = planner.plan(Action(outside, quat, False))
    assert path is not None, reason
    lift = _hand_positions(robot, path)[:3]
    assert np.abs(lift[:, :2] - lift[0, :2]).max() < 0.004 and lift[-1, 2] - lift[0, 2] > 0.015  # straight up
    assert planner.move(Action(outside, quat, False)).ok
    assert planner.move(Action(inside, quat, True, ignore_collisions=True)).ok
    world.settle(120)
    put = world.pose(block)[0]
    assert unit.contains(0, put)

    away = Action((0.3, -0.1, TABLE_HEIGHT + 0.3), top_down_quat(0.0), True)
    path, reason = planner.plan(away)
    assert path is not None, reason
    hand = _hand_positions(robot, path)
    back = hand[:int(np.argmax(np.linalg.norm(np.diff(hand, axis=0), axis=1) > 1.5 * cfg.cartesian_step)) + 1]
    assert len(back) >= 3 and _off_line(back) < 0.003  # a straight line, cartesian_step a step...
    assert (back[-1] - back[0]) @ unit.inward < -0.02  # ...out of the cupboard
    assert planner.move(away).ok
    assert np.linalg.norm(world.pose(block)[0] - put) < 0.01
