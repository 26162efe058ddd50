import numpy as np
import pytest

from clap_core.sim.action import Action
from clap_core.sim.assets import load_urdf
from clap_core.sim.assets.objects import block_urdf
from clap_core.sim.motion import MotionPlanner
from clap_core.sim.robot import HOME, Panda
from clap_core.sim.transforms import top_down_quat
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
