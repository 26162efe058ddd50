"""`clap export --format lerobot`: a two-episode dataset read back with the readers LeRobot's loader uses
(pyarrow / pandas for the parquet files, ffmpeg for the mp4s): frames, actions, step instructions, tasks and
depth match the episode files, and the parquet carries the feature schema LeRobot's writer stores (read back
by Hugging Face `datasets` where it is installed)."""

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


def test_frames_carry_the_feature_schema_lerobots_writer_stores(exported):
    """What LeRobot 0.4.4's writer (through `datasets` 4) puts in the frames' parquet for these features: each
    column's feature under `huggingface`, and the matrices and depth as `datasets`' ArrayND extension types,
    without which `lerobot-edit-dataset` cannot rebuild the columns it copies."""
    _, _, out = exported
    schema = pq.read_schema(out / "data/chunk-000/file-000.parquet")
    features = json.loads(schema.metadata[b"huggingface"])["info"]["features"]
    info = json.loads((out / "meta/info.json").read_text())["features"]
    assert list(features) == [key for key, feature in info.items() if feature["dtype"] != "video"] == schema.names
    assert features["observation.depth.front"] == {"shape": [1, 32, 32], "dtype": "float32", "_type": "Array3D"}
    assert features["observation.intrinsics.front"] == {"shape": [3, 3], "dtype": "float32", "_type": "Array2D"}
    assert features["observation.extrinsics.wrist"] == {"shape": [4, 4], "dtype": "float32", "_type": "Array2D"}
    assert features["action"] == {"feature": {"dtype": "float32", "_type": "Value"}, "length": 9, "_type": "List"}
    assert features["step_instruction"] == {"dtype": "string", "_type": "Value"}
    assert features["is_keyframe"] == {"dtype": "bool", "_type": "Value"}
    assert schema.field("observation.depth.front").metadata == {
        b"ARROW:extension:name": b"datasets.features.features.Array3DExtensionType",
        b"ARROW:extension:metadata": b'[[1, 32, 32], "float32"]'}
    assert schema.field("observation.extrinsics.wrist").metadata == {
        b"ARROW:extension:name": b"datasets.features.features.Array2DExtensionType",
        b"ARROW:extension:metadata": b'[[4, 4], "float32"]'}


def test_hugging_face_datasets_reads_the_matrices_and_depth_as_arrays(exported, tmp_path):
    datasets = pytest.importorskip("datasets")  # not a dependency: LeRobot brings it
    episodes, _, out = exported
    frames = datasets.Dataset.from_parquet(str(out / "data/chunk-000/file-000.parquet"), cache_dir=str(tmp_path))
    assert frames.features["observation.depth.front"] == datasets.Array3D(shape=(1, 32, 32), dtype="float32")
    assert frames.features["observation.extrinsics.front"] == datasets.Array2D(shape=(4, 4), dtype="float32")
    table = frames.with_format("arrow")[:]  # not numpy: its formatter imports torchvision's video reader
    front = episodes[0].cameras.index("front")
    depth = np.array(table.column("observation.depth.front").to_pylist(), dtype=np.float32)[:, 0]
    extrinsics = np.array(table.column("observation.extrinsics.front").to_pylist(), dtype=np.float32)
    np.testing.assert_array_equal(depth, np.concatenate([e.observations["depth"][:, front] for e in episodes]))
    np.testing.assert_array_equal(extrinsics, np.concatenate(
        [e.observations["extrinsics"][:, front] for e in episodes]).astype(np.float32))


def test_episode_stats_are_flat_where_lerobots_edit_tools_read_them(exported):
    """LeRobot's writer reduces a matrix or a depth image over every axis but the last; its edit tools read the
    episodes' statistics back with pandas, and aggregate only flat lists (or an image's (C, 1, 1))."""
    _, _, out = exported
    row = pq.read_table(out / "meta/episodes/chunk-000/file-000.parquet").to_pylist()[0]
    assert np.array(row["stats/observation.depth.front/mean"]).shape == (32,)
    assert np.array(row["stats/observation.intrinsics.front/q50"]).shape == (3,)
    assert np.array(row["stats/observation.images.front/std"]).shape == (3, 1, 1)
    stats = json.loads((out / "meta/stats.json").read_text())
    assert np.array(stats["observation.extrinsics.wrist"]["max"]).shape == (4,)


def test_a_folder_that_holds_something_is_refused(exported, tmp_path):
    _, data, _ = exported
    (tmp_path / "note.txt").write_text("mine\n")
    result = runner.invoke(app, ["export", str(data), str(tmp_path)])
    assert result.exit_code == 2 and "not empty" in result.output
    assert [p.name for p in tmp_path.iterdir()] == ["note.txt"]
