import numpy as np
import pytest

from clap_core.data.collect import CollectConfig, collect
from clap_core.data.dataset import Dataset
from clap_core.errors import SceneError
from clap_core.evaluation.episode import run_episode
from clap_core.policy.expert import ExpertPolicy
from clap_core.sim.cameras import CameraConfig
from clap_core.tasks.env import EnvConfig, TaskEnv
from clap_core.tasks.push_button import PushButton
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


def test_the_crowded_grocery_scene_builds_with_all_seven_items_on_the_table():
    """Scene 1006 of put_all_groceries_in_cupboard+0 (test seed 1) once ran out of room before restarts."""
    env = TaskEnv("put_all_groceries_in_cupboard+0", EnvConfig(cameras=CameraConfig(32)))
    try:
        env.reset(1006)
        xy = np.array([env.world.pose(name)[0][:2] for name, _ in env.task.param])
        assert len(xy) == 7 and np.all(np.abs(xy[:, 1]) <= 0.36) and not env.task.success(env)
    finally:
        env.close()


class _LuckyDraw(PushButton):
    """push_button whose expert does nothing and which counts as solved only when its scene drew a number
    above one half: a task whose expert fails on some placements."""

    scenes_checked_by_expert = True

    def build(self, env, rng):
        self.draw = rng.uniform()
        super().build(env, rng)

    def success(self, env):
        return self.draw > 0.5

    def expert(self, env):
        return iter(())


def test_a_scene_checked_by_the_expert_is_drawn_again_until_the_expert_solves_it():
    env = TaskEnv(_LuckyDraw(0), EnvConfig(cameras=CameraConfig(32)))
    try:
        seeds = [seed for seed in range(20) if np.random.default_rng(seed).uniform() <= 0.5]
        assert seeds, "no seed whose first placement fails"
        for seed in seeds[:3]:
            env.reset(seed)
            assert env.success()
            kept = {name: env.world.pose(name)[0] for name in env.world.scene_objects()}
            env.reset(seed)  # the same seed, the same kept scene
            for name, position in kept.items():
                np.testing.assert_array_equal(env.world.pose(name)[0], position)
    finally:
        env.close()


def test_a_scene_the_expert_never_solves_is_a_clear_error(monkeypatch):
    monkeypatch.setattr(_LuckyDraw, "success", lambda self, env: False)
    env = TaskEnv(_LuckyDraw(0), EnvConfig(cameras=CameraConfig(32)))
    try:
        with pytest.raises(SceneError, match=r"push_button\+0 scene 3: the expert solved none of 20 placements"):
            env.reset(3)
    finally:
        env.close()


@pytest.fixture
def unbuildable(monkeypatch):
    """push_button with a layout the sampler cannot place: nine 10 cm discs in a 30 cm square."""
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
