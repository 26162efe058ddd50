import numpy as np
import pytest

from clap_core.data.collect import CollectConfig, collect
from clap_core.data.dataset import Dataset
from clap_core.errors import SceneError
from clap_core.evaluation.episode import run_episode
from clap_core.policy.expert import ExpertPolicy
from clap_core.sim.cameras import CameraConfig
from clap_core.tasks.env import EnvConfig, TaskEnv
from clap_core.tasks.scene import sample_positions

SQUARE = ((0.0, 0.0), (0.3, 0.3))


def assert_apart(positions, radius, margin=0.02):
    xy = np.array([p[:2] for p in positions])
    assert np.all((xy >= radius) & (xy <= 0.3 - radius))
    distances = np.linalg.norm(xy[:, None] - xy[None], axis=-1) + np.eye(len(xy))
    assert distances.min() >= 2 * radius + margin


def test_a_crowded_region_is_drawn_again_until_everything_fits():
    rng_seed = 1  # the first arrangement of this seed leaves no room for the fourth disc
    with pytest.raises(SceneError):
        sample_positions(np.random.default_rng(rng_seed), [0.05] * 4, SQUARE, max_tries=200, restarts=1)
    assert_apart(sample_positions(np.random.default_rng(rng_seed), [0.05] * 4, SQUARE, max_tries=200), 0.05)


def test_a_scene_placed_at_the_first_attempt_is_the_same_as_without_restarts():
    once = sample_positions(np.random.default_rng(0), [0.05] * 4, SQUARE, max_tries=200, restarts=1)
    again = sample_positions(np.random.default_rng(0), [0.05] * 4, SQUARE, max_tries=200)
    np.testing.assert_array_equal(once, again)


def test_what_cannot_fit_is_a_clear_error():
    with pytest.raises(SceneError, match="could not place 9 objects"):
        sample_positions(np.random.default_rng(0), [0.1] * 9, SQUARE, max_tries=20, restarts=3)


def test_the_crowded_grocery_scene_that_failed_to_build_builds():
    """Scene 1006 of put_all_groceries_in_cupboard+0 (test seed 1) ran out of room before restarts."""
    env = TaskEnv("put_all_groceries_in_cupboard+0", EnvConfig(cameras=CameraConfig(32)))
    try:
        env.reset(1006)
        items = env.task.param
        xy = np.array([env.world.pose(name)[0][:2] for name in items])
        assert len(xy) == 4 and np.all(np.abs(xy[:, 1]) <= 0.30) and not env.task.success(env)
    finally:
        env.close()


@pytest.fixture
def unbuildable(monkeypatch):
    """push_button with a layout the sampler cannot place: nine 10 cm discs in a 30 cm square."""
    from clap_core.tasks.push_button import PushButton

    def crowded(self, env, rng):
        sample_positions(rng, [0.1] * 9, SQUARE, max_tries=20, restarts=3)

    monkeypatch.setattr(PushButton, "build", crowded)
    return "push_button+0"


def test_an_unbuildable_scene_names_its_variation_and_seed(unbuildable):
    env = TaskEnv(unbuildable, EnvConfig(cameras=CameraConfig(32)))
    try:
        with pytest.raises(SceneError, match=r"push_button\+0 scene 7: could not place 9 objects"):
            env.reset(7)
        result = run_episode(env, ExpertPolicy(), 7)
        assert not result.success and result.steps == 0 and result.reason.startswith("scene_error: push_button+0")
    finally:
        env.close()


def test_collect_records_an_unbuildable_scene_as_settled(unbuildable, tmp_path):
    config = CollectConfig(tasks=(unbuildable,), episodes_per_variation=2, image_size=32)
    total, outcomes = collect(tmp_path, config)
    assert total == 2 and not any(o.success for o in outcomes)
    failures = Dataset(tmp_path).failures()
    assert [(f["kind"], f["seed"]) for f in failures] == [("episodes", 0), ("episodes", 1)]
    assert all(f["reason"].startswith("scene_error") for f in failures)
    assert collect(tmp_path, config)[0] == 0  # settled: a rerun does not try them again
    scenes = CollectConfig(tasks=(unbuildable,), object_scenes=1, image_size=32)
    total, outcomes = collect(tmp_path, scenes)  # another kind: episode failures do not settle its seeds
    assert total == 1 and not next(outcomes).success
    assert len(Dataset(tmp_path).failures("object_scenes")) == 1
