"""`clap export --format lerobot`: a dataset folder as a LeRobot dataset, format v3.0 (LeRobot's current one):

    OUT/meta/info.json                                  codebase_version v3.0, fps, features, totals, path templates
    OUT/meta/stats.json                                 per feature: min, max, mean, std, count, q01..q99
    OUT/meta/tasks.parquet                              task (the index) -> task_index; a task is an episode's instruction
    OUT/meta/episodes/chunk-000/file-000.parquet        per episode: length, tasks, where its frames and videos lie, stats
    OUT/data/chunk-000/file-000.parquet                 one row per frame
    OUT/videos/observation.images.<camera>/chunk-000/file-000.mp4   RGB of every episode, one after the other

A frame is one recorded observation: the observation at each keyframe (`is_keyframe`), where the policy
chooses that keyframe action, and the follow-ups recorded on the way from the previous one. Each frame carries
the keyframe action it is paired with (`action`: xyz, quaternion xyzw, gripper open, ignore collisions;
`keyframe_index`), the step instruction of that keyframe (`step_instruction`), the task (`task_index`, the
episode's instruction), the gripper state (`observation.state`), the joints, and each camera's RGB (h264 mp4),
metric depth, intrinsics and extrinsics. The frames are not evenly spaced in time (keyframes are whole motions
apart): `fps` is nominal, the follow-ups' 20 Hz, and `timestamp` is frame_index / fps, which places each frame
in the videos.

Depth is not put in a video: mp4 is lossy and 8 bits (LeRobot's own depth video quantises to 12 bits on a log
scale). It is a float32 column per camera, `observation.depth.<camera>` of shape (1, H, W), in metres, the
values of the episode files bit for bit. Segmentation ids are not exported.

The frames' parquet carries the schema LeRobot's writer gives it through Hugging Face `datasets`
(`get_hf_features_from_features`): each column's feature (Value, List of a length, Array2D / Array3D) under the
`huggingface` key of the schema metadata, and the matrices and depth images as `datasets`' Array2D / Array3D
extension types. LeRobot's edit tools (`lerobot-edit-dataset`) read the frames back with pandas and rebuild them
with those features, which needs the extension types: plain nested lists come back as arrays of arrays that
`datasets` cannot convert.

Everything is written into a temporary sibling folder that becomes OUT once complete, so an interrupted export
never leaves an OUT that looks whole.
"""

from __future__ import annotations

import json
import os
import shutil
from pathlib import Path
from typing import Callable, Iterator

import numpy as np

from ..errors import UsageError
from ..files import writing
from ..h264 import H264Writer
from ..validation import check_output_dir
from .dataset import Dataset
from .episode import Episode, read_episode

CODEBASE_VERSION = "v3.0"
FPS = 20  # nominal: the follow-up observations are 0.05 s apart (RLBench's control rate)
CHUNKS_SIZE, DATA_FILE_MB, VIDEO_FILE_MB = 1000, 100, 200  # LeRobot's defaults
CHUNK_FILE = "chunk-{chunk_index:03d}/file-{file_index:03d}"
DATA_PATH = "data/" + CHUNK_FILE + ".parquet"
VIDEO_PATH = "videos/{video_key}/" + CHUNK_FILE + ".mp4"
EPISODES_PATH = "meta/episodes/" + CHUNK_FILE + ".parquet"
QUANTILES = (0.01, 0.10, 0.50, 0.90, 0.99)
ACTION_NAMES = ["x", "y", "z", "qx", "qy", "qz", "qw", "gripper_open", "ignore_collisions"]
STATE_NAMES = ["x", "y", "z", "qx", "qy", "qz", "qw", "gripper_open"]


def _import_writers():
    try:
        import pandas
        import pyarrow
        import pyarrow.parquet
    except ImportError:
        raise UsageError("the LeRobot export writes parquet with pyarrow and pandas: pip install pyarrow pandas "
                         "(the project's `lerobot` extra)") from None
    return pandas, pyarrow, pyarrow.parquet


def _vector(dtype: str, names: list[str]) -> dict:
    return {"dtype": dtype, "shape": [len(names)], "names": names}


def lerobot_features(cameras: tuple[str, ...], size: int, joints: int) -> dict:
    """The feature schema of meta/info.json (LeRobot's five index features included)."""
    features = {}
    for camera in cameras:
        features[f"observation.images.{camera}"] = {
            "dtype": "video", "shape": [size, size, 3], "names": ["height", "width", "channels"],
            "info": {"video.height": size, "video.width": size, "video.codec": "h264", "video.pix_fmt": "yuv420p",
                     "video.is_depth_map": False, "video.fps": FPS, "video.channels": 3, "has_audio": False}}
    for camera in cameras:
        features[f"observation.depth.{camera}"] = {"dtype": "float32", "shape": [1, size, size],
                                                   "names": ["channels", "height", "width"], "info": {"unit": "m"}}
        features[f"observation.intrinsics.{camera}"] = {"dtype": "float32", "shape": [3, 3], "names": None}
        features[f"observation.extrinsics.{camera}"] = {"dtype": "float32", "shape": [4, 4], "names": None,
                                                        "info": {"frame": "camera to world, OpenCV axes"}}
    features["observation.state"] = _vector("float32", STATE_NAMES)
    features["observation.joints"] = _vector("float32", [f"joint_{i}" for i in range(joints)])
    features["action"] = _vector("float32", ACTION_NAMES)
    features["is_keyframe"] = {"dtype": "bool", "shape": [1], "names": None}
    features["keyframe_index"] = {"dtype": "int64", "shape": [1], "names": None}
    features["step_instruction"] = {"dtype": "string", "shape": [1], "names": None}
    for name, dtype in (("timestamp", "float32"), ("frame_index", "int64"), ("episode_index", "int64"),
                        ("index", "int64"), ("task_index", "int64")):
        features[name] = {"dtype": dtype, "shape": [1], "names": None}
    return features


def episode_frames(episode: Episode, episode_index: int, first_index: int, task_index: int) -> dict[str, np.ndarray]:
    """Every column of the episode's frames (videos: the RGB arrays to encode), one row per observation."""
    obs, n = episode.observations, len(episode.obs_action)
    actions = np.stack([kf.action.to_array() for kf in episode.keyframes]).astype(np.float32)
    columns: dict[str, np.ndarray] = {}
    for c, camera in enumerate(episode.cameras):
        columns[f"observation.images.{camera}"] = obs["rgb"][:, c]
        columns[f"observation.depth.{camera}"] = obs["depth"][:, c, None].astype(np.float32)
        columns[f"observation.intrinsics.{camera}"] = obs["intrinsics"][:, c].astype(np.float32)
        columns[f"observation.extrinsics.{camera}"] = obs["extrinsics"][:, c].astype(np.float32)
    columns["observation.state"] = np.concatenate([obs["gripper_pose"], obs["gripper_open"][:, None]], 1).astype(np.float32)
    columns["observation.joints"] = obs["joints"].astype(np.float32)
    columns["action"] = actions[episode.obs_action]
    columns["is_keyframe"] = episode.obs_is_keyframe.astype(bool)
    columns["keyframe_index"] = episode.obs_action.astype(np.int64)
    columns["step_instruction"] = np.array([episode.keyframes[k].step for k in episode.obs_action], dtype=object)
    columns["frame_index"] = np.arange(n, dtype=np.int64)
    columns["timestamp"] = (columns["frame_index"] / FPS).astype(np.float32)
    columns["episode_index"] = np.full(n, episode_index, dtype=np.int64)
    columns["index"] = np.arange(first_index, first_index + n, dtype=np.int64)
    columns["task_index"] = np.full(n, task_index, dtype=np.int64)
    return columns


def feature_stats(values: np.ndarray, feature: dict) -> dict[str, np.ndarray]:
    """LeRobot's statistics of one feature over an episode's frames, as its writer computes them: per channel
    for images (RGB scaled to [0, 1]), shaped (C, 1, 1); for the others, over every axis but the last (per
    element of a vector; per column of a matrix or a depth image), so they are flat. LeRobot's edit tools read
    episodes' statistics back with pandas and can aggregate only flat ones (or an image's (C, 1, 1))."""
    values = np.asarray(values)
    frames = len(values)
    if feature["dtype"] == "video":
        values, axes, keep = values.transpose(0, 3, 1, 2).astype(np.float64) / 255.0, (0, 2, 3), True  # (N, C, H, W)
    else:
        values, axes, keep = values.astype(np.float64).reshape(-1, feature["shape"][-1]), 0, False
    stats = {"min": values.min(axes, keepdims=keep), "max": values.max(axes, keepdims=keep),
             "mean": values.mean(axes, keepdims=keep), "std": values.std(axes, keepdims=keep)}
    for q in QUANTILES:
        stats[f"q{round(q * 100):02d}"] = np.quantile(values, q, axis=axes, keepdims=keep)
    if keep:
        stats = {k: v[0] for k, v in stats.items()}  # (C, 1, 1)
    stats["count"] = np.array([frames])
    return stats


def aggregate_stats(parts: list[dict[str, np.ndarray]]) -> dict[str, np.ndarray]:
    """Episodes' statistics combined as LeRobot does: exact min, max, mean and std; quantiles weighted by count."""
    counts = np.array([p["count"][0] for p in parts], dtype=np.float64)
    weights = counts.reshape(-1, *([1] * parts[0]["mean"].ndim)) / counts.sum()
    means = np.stack([p["mean"] for p in parts])
    mean = (weights * means).sum(0)
    variance = (weights * (np.stack([p["std"] for p in parts]) ** 2 + (means - mean) ** 2)).sum(0)
    out = {"min": np.min([p["min"] for p in parts], 0), "max": np.max([p["max"] for p in parts], 0),
           "mean": mean, "std": np.sqrt(variance), "count": np.array([int(counts.sum())])}
    for key in parts[0]:
        if key.startswith("q"):
            out[key] = (weights * np.stack([p[key] for p in parts])).sum(0)
    return out


class _RollingFiles:
    """Files of one kind (the frames' parquet, one camera's mp4) filled episode after episode; a new file starts
    when the current one has reached its size limit, as LeRobot's writer does."""

    def __init__(self, root: Path, template: str, limit_mb: float, open_file: Callable[[Path], object],
                 **keys):
        self.root, self.template, self.limit, self.open_file, self.keys = root, template, limit_mb * 2**20, open_file, keys
        self.chunk, self.file, self.handle, self.start = 0, -1, None, 0

    def path(self) -> Path:
        return self.root / self.template.format(chunk_index=self.chunk, file_index=self.file, **self.keys)

    def current(self, position: int):
        """The open file for the next episode (position: the frames written before it, over all files)."""
        if self.handle is None or (self.path().exists() and self.path().stat().st_size >= self.limit):
            self.close()
            self.file += 1
            if self.file == CHUNKS_SIZE:
                self.chunk, self.file = self.chunk + 1, 0
            self.path().parent.mkdir(parents=True, exist_ok=True)
            self.handle, self.start = self.open_file(self.path()), position
        return self.handle

    def close(self) -> None:
        if self.handle is not None:
            self.handle.close()
            self.handle = None


def hf_features(features: dict) -> dict:
    """The Hugging Face `datasets` feature of each parquet column, serialised as `datasets` 4 does, by LeRobot's
    rule: a scalar is a Value, a vector a List of its length, a matrix or image an Array2D / Array3D."""
    out = {}
    for key, feature in features.items():
        if feature["dtype"] == "video":
            continue
        dtype, shape = feature["dtype"], feature["shape"]
        value = {"dtype": dtype, "_type": "Value"}
        if shape == [1]:
            out[key] = value
        elif len(shape) == 1:
            out[key] = {"feature": value, "length": shape[0], "_type": "List"}
        else:
            out[key] = {"shape": shape, "dtype": dtype, "_type": f"Array{len(shape)}D"}
    return out


def parquet_schema(features: dict, pa):
    """The frames' arrow schema as LeRobot's writer stores it: the features under `huggingface`, and each
    ArrayND column as `datasets`' extension type. The type is written as Arrow's spec puts any extension type
    on disk (its name and serialised parameters in the field's metadata, over nested-list storage), so that
    `datasets` rebuilds it on reading without being needed to write it."""
    described, fields = hf_features(features), []
    for key, feature in described.items():
        kind = feature["_type"]
        if kind == "Value":
            fields.append(pa.field(key, _arrow_type(feature["dtype"], pa)))
        elif kind == "List":
            fields.append(pa.field(key, pa.list_(_arrow_type(feature["feature"]["dtype"], pa), feature["length"])))
        else:
            storage = _arrow_type(feature["dtype"], pa)
            for _ in feature["shape"]:
                storage = pa.list_(storage)
            extension = {"ARROW:extension:name": f"datasets.features.features.{kind}ExtensionType",
                         "ARROW:extension:metadata": json.dumps([feature["shape"], feature["dtype"]])}
            fields.append(pa.field(key, storage, metadata=extension))
    return pa.schema(fields, metadata={"huggingface": json.dumps({"info": {"features": described}})})


def _arrow_type(dtype: str, pa):
    return pa.string() if dtype == "string" else pa.from_numpy_dtype(np.dtype(dtype))


def _stats_columns(stats: dict[str, dict[str, np.ndarray]]) -> dict:
    return {f"stats/{key}/{name}": value.tolist() for key, feature in stats.items() for name, value in feature.items()}


def export_lerobot(data_dir: Path | str, out_dir: Path | str) -> tuple[int, Iterator[int]]:
    """Check the dataset and `out_dir` (which must not hold anything yet), then return the number of episodes
    and an iterator that writes them as a LeRobot v3.0 dataset, yielding as each is written; OUT is in place
    (meta/info.json and all) once it is exhausted."""
    pandas, pa, pq = _import_writers()

    dataset, rows = Dataset.open(data_dir)
    config = dataset.meta()["configs"]["episodes"]
    cameras, size = tuple(config["cameras"]), int(config["image_size"])
    if size % 2:
        raise UsageError(f"{data_dir} has {size} px images; h264 in yuv420p needs an even size")
    out_dir = check_output_dir(out_dir, "export folder")
    if out_dir.exists() and any(out_dir.iterdir()):
        raise UsageError(f"export folder {out_dir} is not empty; choose a new one")

    def run() -> Iterator[int]:
        tmp = out_dir.with_name(f".{out_dir.name}.{os.getpid()}.tmp")
        shutil.rmtree(tmp, ignore_errors=True)
        tmp.mkdir(parents=True)
        try:
            with writing(out_dir):  # a full disk under any of its files: one line naming the export
                yield from _write(tmp, dataset, rows, cameras, size, pandas, pa, pq)
                if out_dir.exists():
                    out_dir.rmdir()
                os.replace(tmp, out_dir)
        finally:
            shutil.rmtree(tmp, ignore_errors=True)

    return len(rows), run()


def _write(root: Path, dataset: Dataset, rows: list[dict], cameras, size, pandas, pa, pq) -> Iterator[int]:
    video_keys = [f"observation.images.{c}" for c in cameras]
    layout = dataset.layout()
    tasks: dict[str, int] = {}
    features = schema = None  # known from the first episode (the number of joints)
    data = _RollingFiles(root, DATA_PATH, DATA_FILE_MB, lambda p: pq.ParquetWriter(p, schema, compression="snappy"))
    videos = {key: _RollingFiles(root, VIDEO_PATH, VIDEO_FILE_MB, lambda p: H264Writer(
        p, FPS, ("-crf", "18", "-g", "2"), block=1), video_key=key) for key in video_keys}
    episode_rows, episode_stats = [], []
    total = 0
    try:
        for episode_index, row in enumerate(rows):
            episode = read_episode(dataset.root / row["file"], layout=layout)
            task_index = tasks.setdefault(episode.instruction, len(tasks))
            columns = episode_frames(episode, episode_index, total, task_index)
            n = len(columns["index"])
            if features is None:
                features = lerobot_features(cameras, size, columns["observation.joints"].shape[1])
                schema = parquet_schema(features, pa)
            stats = {k: feature_stats(v, features[k]) for k, v in columns.items() if features[k]["dtype"] != "string"}
            meta = {"episode_index": episode_index, "tasks": [episode.instruction], "length": n}
            data.current(total).write_table(_table(columns, features, pa, schema))
            meta |= {"data/chunk_index": data.chunk, "data/file_index": data.file,
                     "dataset_from_index": total, "dataset_to_index": total + n}
            for key in video_keys:
                writer = videos[key].current(total)
                for frame in columns[key]:
                    writer.append_data(frame)
                start = total - videos[key].start
                meta |= {f"videos/{key}/chunk_index": videos[key].chunk, f"videos/{key}/file_index": videos[key].file,
                         f"videos/{key}/from_timestamp": start / FPS, f"videos/{key}/to_timestamp": (start + n) / FPS}
            meta |= {"meta/episodes/chunk_index": 0, "meta/episodes/file_index": 0,
                     "variation_id": episode.id, "seed": episode.seed}
            episode_rows.append(meta | _stats_columns(stats))
            episode_stats.append(stats)
            total += n
            yield episode_index
    finally:  # every file closed, even after one that failed: an ffmpeg left running would outlive the export
        failures = []
        for files in (data, *videos.values()):
            try:
                files.close()
            except OSError as e:
                failures.append(e)
        if failures:
            raise failures[0]

    path = root / EPISODES_PATH.format(chunk_index=0, file_index=0)
    path.parent.mkdir(parents=True)
    pq.write_table(pa.Table.from_pylist(episode_rows), path)
    pandas.DataFrame({"task_index": list(tasks.values())},
                     index=pandas.Index(list(tasks), name="task")).to_parquet(root / "meta" / "tasks.parquet")
    stats = {key: {k: v.tolist() for k, v in aggregate_stats([s[key] for s in episode_stats]).items()}
             for key in episode_stats[0]}
    (root / "meta" / "stats.json").write_text(json.dumps(stats, indent=2))
    info = {"codebase_version": CODEBASE_VERSION, "robot_type": "franka_panda", "total_episodes": len(rows),
            "total_frames": total, "total_tasks": len(tasks), "chunks_size": CHUNKS_SIZE,
            "data_files_size_in_mb": DATA_FILE_MB, "video_files_size_in_mb": VIDEO_FILE_MB, "fps": FPS,
            "splits": {"train": f"0:{len(rows)}"}, "data_path": DATA_PATH, "video_path": VIDEO_PATH,
            "features": features}
    (root / "meta" / "info.json").write_text(json.dumps(info, indent=4))


def _table(columns: dict[str, np.ndarray], features: dict, pa, schema):
    """The episode's frames as an arrow table of `schema`: scalars as values, vectors as fixed-size lists,
    matrices and depth images as nested lists (the storage of `datasets`' Array2D / Array3D)."""
    arrays = {}
    for key, feature in features.items():
        if feature["dtype"] == "video":
            continue
        values = columns[key]
        if feature["dtype"] == "string":
            arrays[key] = pa.array(values.tolist(), pa.string())
        elif feature["shape"] == [1]:
            arrays[key] = pa.array(values)
        elif len(feature["shape"]) == 1:
            arrays[key] = pa.FixedSizeListArray.from_arrays(pa.array(values.reshape(-1)), feature["shape"][0])
        else:
            array = pa.array(values.reshape(-1))
            for length in reversed(feature["shape"]):
                offsets = np.arange(0, len(array) + 1, length, dtype=np.int32)
                array = pa.ListArray.from_arrays(pa.array(offsets), array)
            arrays[key] = array
    return pa.table(arrays).cast(schema)
