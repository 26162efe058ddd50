import numpy as np
import torch

from clap_core.geometry import AugmentConfig, RigidTransform, random_transform
from clap_core.sim.action import Action
from clap_core.sim.transforms import matrix_from_quat, top_down_quat, yaw_of

OBJECT = np.array([0.3, 0.1, 0.78])
# a top-down grasp 2 cm above the object, fingers closing at 30 deg
ACTION = Action(tuple(OBJECT + [0.0, 0.0, 0.02]), tuple(top_down_quat(np.radians(30))), gripper_open=True)


def _sample(rng):
    cloud = torch.tensor(OBJECT + rng.uniform(-0.05, 0.05, (300, 3)), dtype=torch.float64)
    return cloud, torch.tensor(OBJECT)


def test_cloud_keypoint_and_action_move_together():
    rng = np.random.default_rng(0)
    for _ in range(20):
        cloud, keypoint = _sample(rng)
        transform = random_transform(rng, AugmentConfig(), ACTION)
        new_cloud, new_keypoint, new_action = transform.apply(cloud), transform.apply(keypoint), transform.apply_action(ACTION)
        # rigid: distances from the keypoint to the cloud's points are kept
        assert torch.allclose((new_cloud - new_keypoint).norm(dim=1), (cloud - keypoint).norm(dim=1))
        # the action stays at the same place relative to the object: offset rotated by the same yaw
        yaw = yaw_of(new_action.quaternion) - yaw_of(ACTION.quaternion)
        c, s = np.cos(yaw), np.sin(yaw)
        offset = np.asarray(ACTION.position) - OBJECT
        rotated = np.array([c * offset[0] - s * offset[1], s * offset[0] + c * offset[1], offset[2]])
        assert np.allclose(np.asarray(new_action.position) - new_keypoint.numpy(), rotated)
        # the gripper's orientation relative to the object's frame is unchanged; w >= 0
        world_yaw = np.array([[c, -s, 0], [s, c, 0], [0, 0, 1]])
        assert np.allclose(matrix_from_quat(new_action.quaternion), world_yaw @ matrix_from_quat(ACTION.quaternion))
        assert new_action.quaternion[3] >= 0
        assert new_action.gripper_open == ACTION.gripper_open


def test_draws_stay_in_the_configured_ranges_and_cover_them():
    rng = np.random.default_rng(1)
    config = AugmentConfig(max_translation=(0.1, 0.05, 0.0), max_yaw_deg=30)
    draws = [random_transform(rng, config) for _ in range(300)]
    translations = np.array([t.translation for t in draws])
    yaws = np.degrees([np.arctan2(t.rotation[1, 0], t.rotation[0, 0]) for t in draws])
    assert np.all(np.abs(translations) <= [0.1, 0.05, 0.0])
    assert np.all(np.abs(yaws) <= 30)
    assert np.abs(translations[:, 0]).max() > 0.09 and np.abs(yaws).max() > 27


def test_the_same_seed_gives_the_same_augmentation():
    cloud, keypoint = _sample(np.random.default_rng(2))
    a, b = (random_transform(np.random.default_rng(7), AugmentConfig(), ACTION) for _ in range(2))
    assert torch.equal(a.apply(cloud), b.apply(cloud)) and a.apply_action(ACTION) == b.apply_action(ACTION)


def test_an_action_is_never_pushed_out_of_the_bounds():
    edge = Action((0.69, 0.49, 1.59), (0, 0, 0, 1), gripper_open=True)
    rng = np.random.default_rng(3)
    for _ in range(50):
        moved = random_transform(rng, AugmentConfig(), edge).apply_action(edge)
        assert np.all(np.asarray(moved.position) <= [0.7, 0.5, 1.6])


def test_nan_padding_survives_augmentation():
    cloud = torch.tensor([[0.1, 0.2, 0.9], [np.nan, np.nan, np.nan]])
    new_cloud = random_transform(np.random.default_rng(4), AugmentConfig(), ACTION).apply(cloud)
    assert torch.isnan(new_cloud[1]).all() and not torch.isnan(new_cloud[0]).any()


def test_a_pose_moves_like_an_action():
    """The gripper's pose (position, quaternion xyzw) follows the same motion as the target action."""
    transform = random_transform(np.random.default_rng(5), AugmentConfig(), ACTION)
    pose = transform.apply_pose(np.concatenate([ACTION.position, ACTION.quaternion]))
    moved = transform.apply_action(ACTION)
    np.testing.assert_allclose(pose, np.concatenate([moved.position, moved.quaternion]))
    identity = RigidTransform.identity().apply_pose(np.concatenate([ACTION.position, ACTION.quaternion]))
    np.testing.assert_allclose(identity, np.concatenate([ACTION.position, ACTION.quaternion]), atol=1e-12)
