"""`clap export --format lerobot`: a two-episode dataset read back with the readers LeRobot's loader uses
(pyarrow / pandas for the parquet files, ffmpeg for the mp4s): frames, actions, step instructions, tasks and
depth match the episode files."""

import json

import imageio.v2 as imageio
import numpy as np
import pandas as pd
import pyarrow.parquet as pq
import pytest
from typer.testing import CliRunner

from clap_cli.main import app
from clap_core.data.collect import CollectConfig, collect
from clap_core.data.dataset import Dataset

pytestmark = pytest.mark.xdist_group("test_lerobot_format")  # one xdist worker builds the exported dataset once

runner = CliRunner()


@pytest.fixture(scope="module")
def exported(tmp_path_factory):
    data = tmp_path_factory.mktemp("two-episodes")
    list(collect(data, CollectConfig(tasks=("push_button+0",), episodes_per_variation=2, image_size=32,
                                     followup_observations=1))[1])
    out = tmp_path_factory.mktemp("export") / "lerobot"
    result = runner.invoke(app, ["export", str(data), str(out), "--format", "lerobot"])
    assert result.exit_code == 0, result.output
    return list(Dataset(data).episodes()), data, out


def test_exported_frames_match_the_episodes(exported):
    episodes, _, out = exported
    info = json.loads((out / "meta/info.json").read_text())
    assert info["codebase_version"] == "v3.0" and info["total_episodes"] == 2 == len(episodes)
    assert info["total_frames"] == sum(len(e.obs_action) for e in episodes)
    frames = pq.read_table(out / "data/chunk-000/file-000.parquet").to_pydict()
    meta = pq.read_table(out / "meta/episodes/chunk-000/file-000.parquet").to_pylist()
    tasks = pd.read_parquet(out / "meta/tasks.parquet")
    for episode, row in zip(episodes, meta):
        rows = slice(row["dataset_from_index"], row["dataset_to_index"])
        assert row["length"] == len(episode.obs_action) and row["tasks"] == [episode.instruction]
        assert frames["episode_index"][rows] == [row["episode_index"]] * row["length"]
        actions = np.stack([kf.action.to_array() for kf in episode.keyframes])[episode.obs_action]
        np.testing.assert_array_equal(np.array(frames["action"][rows]), actions.astype(np.float32))
        assert frames["step_instruction"][rows] == [episode.keyframes[k].step for k in episode.obs_action]
        assert frames["is_keyframe"][rows] == episode.obs_is_keyframe.tolist()
        assert {tasks.index[i] for i in frames["task_index"][rows]} == {episode.instruction}
        front = episode.cameras.index("front")
        np.testing.assert_array_equal(np.array(frames["observation.depth.front"][rows], dtype=np.float32)[:, 0],
                                      episode.observations["depth"][:, front])  # depth is exact
    assert tasks.index.name == "task"


def test_exported_videos_hold_every_frame_of_each_camera(exported):
    episodes, _, out = exported
    meta = pq.read_table(out / "meta/episodes/chunk-000/file-000.parquet").to_pylist()
    fps = json.loads((out / "meta/info.json").read_text())["fps"]
    for c, camera in enumerate(episodes[0].cameras):
        key = f"observation.images.{camera}"
        video = np.stack(imageio.mimread(out / f"videos/{key}/chunk-000/file-000.mp4", memtest=False))
        assert len(video) == sum(len(e.obs_action) for e in episodes)
        for episode, row in zip(episodes, meta):
            first = round(row[f"videos/{key}/from_timestamp"] * fps)
            decoded = video[first:first + row["length"]].astype(int)
            error = np.abs(decoded - episode.observations["rgb"][:, c]).mean()
            assert error < 6, f"{camera}: mean error {error:.1f} of 255"  # h264 is lossy, not that lossy


def test_stats_cover_the_features_for_normalisation(exported):
    episodes, _, out = exported
    stats = json.loads((out / "meta/stats.json").read_text())
    actions = np.concatenate([np.stack([kf.action.to_array() for kf in e.keyframes])[e.obs_action] for e in episodes])
    np.testing.assert_allclose(stats["action"]["mean"], actions.mean(0), atol=1e-6)
    np.testing.assert_allclose(stats["action"]["std"], actions.std(0), atol=1e-6)
    assert stats["action"]["count"] == [len(actions)]
    assert np.array(stats["observation.images.front"]["mean"]).shape == (3, 1, 1)


def test_a_folder_that_holds_something_is_refused(exported, tmp_path):
    _, data, _ = exported
    (tmp_path / "note.txt").write_text("mine\n")
    result = runner.invoke(app, ["export", str(data), str(tmp_path)])
    assert result.exit_code == 2 and "not empty" in result.output
    assert [p.name for p in tmp_path.iterdir()] == ["note.txt"]
