import json
import subprocess
import sys

import numpy as np
import pytest

from clap_core.data.collect import CollectConfig, collect
from clap_core.data.dataset import Dataset
from clap_core.data.episode import read_episode
from clap_core.data.object_positions import ObjectPositionDataset
from clap_core.data.trajectories import TrajectoryDataset
from clap_core.errors import ClapError, CorruptDataError, UsageError

pytestmark = pytest.mark.xdist_group("test_dataset")  # one xdist worker builds the dataset once

CONFIG = CollectConfig(tasks=("push_button+0", "pick_and_lift+2"), episodes_per_variation=2, image_size=32,
                       followup_observations=2)


@pytest.fixture(scope="module")
def dataset(tmp_path_factory):
    root = tmp_path_factory.mktemp("ds")
    total, outcomes = collect(root, CONFIG)
    outcomes = list(outcomes)
    assert total == 4 and all(o.success for o in outcomes)
    return root


def test_dataset_reads_back_every_field(dataset):
    ds = Dataset(dataset)
    config = ds.meta()["configs"]["episodes"]
    assert config["image_size"] == 32 and config["followup_observations"] == 2
    episodes = list(ds.episodes())
    assert sorted((e.id, e.seed) for e in episodes) == [("pick_and_lift+2", 0), ("pick_and_lift+2", 1),
                                                       ("push_button+0", 0), ("push_button+0", 1)]
    for ep in episodes:
        n, k = len(ep.obs_action), len(ep.keyframes)
        obs = ep.observations
        assert obs["rgb"].shape == (n, 4, 32, 32, 3) and obs["rgb"].dtype == np.uint8
        assert obs["depth"].shape == (n, 4, 32, 32) and obs["depth"].dtype == np.float32
        assert obs["object_id"].shape == obs["link_id"].shape == (n, 4, 32, 32)
        assert obs["intrinsics"].shape == (n, 4, 3, 3) and obs["extrinsics"].shape == (n, 4, 4, 4)
        assert obs["gripper_pose"].shape == (n, 7) and obs["joints"].shape == (n, 7)
        assert obs["gripper_open"].shape == (n,)
        # one keyframe observation per action, each followed by at most m follow-ups
        assert ep.obs_is_keyframe.sum() == k
        assert np.all(np.bincount(ep.obs_action, minlength=k) <= 1 + 2)
        steps = [kf.step for kf in ep.keyframes]
        assert [s for i, s in enumerate(steps) if i == 0 or steps[i - 1] != s] == [s for sub in ep.plan for s in sub]
        assert all(kf.objects for kf in ep.keyframes)
        assert ep.instruction and ep.plan


def test_rerun_resumes_without_redoing_episodes(dataset):
    total, outcomes = collect(dataset, CONFIG)
    assert total == 0 and list(outcomes) == []
    assert len(Dataset(dataset)) == 4


def test_rerun_with_other_camera_settings_is_refused(dataset):
    with pytest.raises(ClapError, match="other camera settings"):
        collect(dataset, CollectConfig(tasks=("push_button+0",), episodes_per_variation=1, image_size=64))


def test_the_renderer_is_a_camera_setting_another_one_may_not_extend(dataset, tmp_path):
    config = Dataset(dataset).meta()["configs"]["episodes"]
    assert config["renderer"] == "tiny"
    (tmp_path / "meta.json").write_text((dataset / "meta.json").read_text())
    with pytest.raises(UsageError, match=r"other camera settings \(32 px, .*renderer tiny\)"):
        Dataset.create(tmp_path, "object_scenes", config | {"renderer": "egl"})


def test_a_dataset_collected_before_the_renderer_was_recorded_was_drawn_by_tiny(dataset, tmp_path):
    meta = json.loads((dataset / "meta.json").read_text())
    legacy = meta["configs"]["episodes"]
    del legacy["renderer"]
    (tmp_path / "meta.json").write_text(json.dumps(meta))
    with pytest.raises(UsageError, match="renderer tiny"):
        Dataset.create(tmp_path, "object_scenes", legacy | {"renderer": "egl"})
    Dataset.create(tmp_path, "object_scenes", legacy | {"renderer": "tiny"})  # the same settings: extended
    assert Dataset(tmp_path).meta()["configs"]["object_scenes"]["renderer"] == "tiny"


def test_an_unknown_renderer_in_meta_json_is_corrupt_data(dataset, tmp_path):
    meta = json.loads((dataset / "meta.json").read_text())
    meta["configs"]["episodes"]["renderer"] = "opengl"
    (tmp_path / "meta.json").write_text(json.dumps(meta))
    with pytest.raises(CorruptDataError, match="episodes's renderer must be one of tiny, egl, got 'opengl'"):
        Dataset(tmp_path).meta()


def test_truncated_episode_file_is_reported_by_name(dataset, tmp_path):
    row = Dataset(dataset).index()[0]
    data = (dataset / row["file"]).read_bytes()
    broken = tmp_path / "broken.npz"
    broken.write_bytes(data[: len(data) // 2])
    with pytest.raises(CorruptDataError, match="broken.npz"):
        read_episode(broken)


def test_newer_format_version_is_refused(dataset, tmp_path):
    meta = json.loads((dataset / "meta.json").read_text())
    meta["format_version"] = 99
    (tmp_path / "meta.json").write_text(json.dumps(meta))
    with pytest.raises(CorruptDataError, match="format version 99"):
        Dataset(tmp_path).meta()


RECORD_IN_FRESH_PROCESS = """
import sys, numpy as np
from clap_core.data.recording import RecordingConfig, record_expert_episode
from clap_core.sim.cameras import CameraConfig
from clap_core.tasks.env import EnvConfig, TaskEnv
env = TaskEnv("pick_and_lift+2", EnvConfig(cameras=CameraConfig(32)))
ep, _ = record_expert_episode(env, 1, RecordingConfig(followup_observations=2))
np.savez(sys.argv[1], actions=np.stack([k.action.to_array() for k in ep.keyframes]), **ep.observations)
"""


def test_same_seed_same_episode_in_a_fresh_process(dataset, tmp_path):
    out = tmp_path / "fresh.npz"
    subprocess.run([sys.executable, "-c", RECORD_IN_FRESH_PROCESS, str(out)], check=True)
    fresh = np.load(out)
    stored = read_episode(dataset / "episodes/pick_and_lift+2/seed000001.npz")
    np.testing.assert_array_equal(fresh["actions"], np.stack([k.action.to_array() for k in stored.keyframes]))
    for name, array in stored.observations.items():
        np.testing.assert_array_equal(fresh[name], array, err_msg=name)


@pytest.mark.parametrize("cls, kind", [(TrajectoryDataset, "episodes"), (ObjectPositionDataset, "object_scenes")])
def test_dataset_classes_refuse_a_missing_or_empty_folder(tmp_path, cls, kind):
    with pytest.raises(UsageError, match="does not exist"):
        cls(tmp_path / "nowhere")
    (tmp_path / "empty").mkdir()
    with pytest.raises(UsageError, match="is not a clap dataset"):
        cls(tmp_path / "empty")
    Dataset.create(tmp_path / "started", kind, {"image_size": 64, "cameras": ["front"]})  # meta.json, no records
    with pytest.raises(UsageError, match=f"holds no {kind.replace('_', ' ')} yet"):
        cls(tmp_path / "started")
    assert UsageError.exit_code == 2
