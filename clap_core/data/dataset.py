"""A dataset folder:

    meta.json              format version, the resolved config of each collection kind that wrote here
    episodes.jsonl         one line per kept expert episode          (files under episodes/, with their size)
    failed.jsonl           seeds that gave no record (expert failure, unbuildable scene), with the kind and reason
    object_scenes.jsonl    one line per object-position scene        (files under object_scenes/)

A folder may come from someone else: an index row's "file" must name a file inside the folder (relative,
no `..`, no symlink out of it); any other row is corruption, refused before anything is read or removed.
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Iterator

from ..errors import CorruptDataError, UsageError
from ..sim.cameras import CAMERA_NAMES, IMAGE_SIZES
from ..sim.world import RENDERERS
from ..files import append_jsonl, read_jsonl, repair_jsonl, write_json_atomic, write_jsonl_atomic
from .archive import FORMAT_VERSION, read_archive
from .episode import Episode, Layout, episode_filename, read_episode
from .object_scenes import ObjectScene, object_scene_filename, read_object_scene

META, FAILED = "meta.json", "failed.jsonl"
INDEX = {"episodes": "episodes.jsonl", "object_scenes": "object_scenes.jsonl"}
CAMERA_SETTINGS = ("image_size", "cameras", "renderer")


def camera_settings(config: dict) -> dict:
    """A collection config's CAMERA_SETTINGS, as meta.json holds it; a dataset collected before the renderer was
    recorded was drawn by TinyRenderer, the only one then."""
    return {k: config.get(k) for k in CAMERA_SETTINGS} | {"renderer": config.get("renderer", "tiny")}


class Dataset:
    """Opens an existing dataset folder or creates one. Index lines are appended by one process (the
    collector's main process) after the record's file is complete, so an interrupted run loses at most
    that line, and the record is collected again."""

    def __init__(self, root: Path | str):
        self.root = Path(root)

    @classmethod
    def create(cls, root: Path | str, kind: str, config: dict) -> "Dataset":
        """Open or start a dataset for `kind` (episodes | object_scenes), refusing other camera settings."""
        ds = cls(root)
        meta_path = ds.root / META
        meta = ds.meta() if meta_path.exists() else {"format_version": FORMAT_VERSION, "configs": {}}
        for other in map(camera_settings, meta["configs"].values()):
            if other != camera_settings(config):
                raise UsageError(f"{ds.root} holds data collected with other camera settings ({other['image_size']} "
                                 f"px, {other['cameras']}, renderer {other['renderer']}); use another folder")
        if kind not in meta["configs"]:
            meta["configs"][kind] = config
            ds.root.mkdir(parents=True, exist_ok=True)
            write_json_atomic(meta_path, meta)
        return ds

    @classmethod
    def open(cls, root: Path | str, kind: str = "episodes") -> tuple["Dataset", list[dict]]:
        """An existing dataset and its index rows of `kind`, for the classes that read one: a folder that
        does not exist, is no dataset or holds no such records is a UsageError saying so."""
        ds, what = cls(root), kind.replace("_", "-")
        if not ds.root.is_dir():
            state = "is not a folder" if ds.root.exists() else "does not exist"
            raise UsageError(f"dataset folder {ds.root} {state} (`clap collect {ds.root}` records one)")
        ds.meta()
        rows = ds.index(kind)
        if not rows:
            how = " --object-scenes N" if kind == "object_scenes" else ""
            raise UsageError(f"dataset {ds.root} holds no {what.replace('-', ' ')} yet "
                             f"(`clap collect {ds.root}{how}` records them)")
        return ds, rows

    def meta(self) -> dict:
        path = self.root / META
        if not path.exists():
            raise UsageError(f"{self.root} is not a clap dataset (no {META})")
        try:
            meta = json.loads(path.read_text())
        except json.JSONDecodeError:
            raise CorruptDataError(f"{path} is not valid JSON") from None
        if not isinstance(meta, dict) or meta.get("format_version") != FORMAT_VERSION:
            version = meta.get("format_version") if isinstance(meta, dict) else None
            raise CorruptDataError(f"{path}: format version {version}, expected {FORMAT_VERSION}")
        configs = meta.get("configs")
        if not isinstance(configs, dict) or not all(isinstance(c, dict) for c in configs.values()):
            raise CorruptDataError(f"{path}: \"configs\" is not an object of collection configs")
        for kind, config in configs.items():  # what the cameras of every later reader are built from
            size, cameras = config.get("image_size"), config.get("cameras")
            if isinstance(size, bool) or not isinstance(size, int) or size not in IMAGE_SIZES:
                raise CorruptDataError(f"{path}: {kind}'s image_size must be a whole number of pixels in "
                                       f"{IMAGE_SIZES.start}..{IMAGE_SIZES.stop - 1}, got {size!r}")
            if cameras is not None and (not isinstance(cameras, list) or not set(cameras) <= set(CAMERA_NAMES)):
                raise CorruptDataError(f"{path}: {kind}'s cameras must be among {', '.join(CAMERA_NAMES)}, got {cameras!r}")
            if camera_settings(config)["renderer"] not in RENDERERS:
                raise CorruptDataError(f"{path}: {kind}'s renderer must be one of {', '.join(RENDERERS)}, "
                                       f"got {config['renderer']!r}")
        return meta

    def layout(self, kind: str = "episodes") -> Layout:
        """What every record's observations hold, by meta.json: what its files are checked against."""
        config = self.meta()["configs"].get(kind, {})
        cameras = config.get("cameras")
        return Layout(len(cameras) if cameras else Layout.cameras, config.get("image_size", Layout.size))

    def index(self, kind: str = "episodes") -> list[dict]:
        """The index rows of `kind`, each checked to name a file inside the dataset (see `path`)."""
        path = self.root / INDEX[kind]
        rows = read_jsonl(path)
        for n, row in enumerate(rows, 1):
            missing = [key for key in ("id", "seed") if key not in row]
            if missing:
                raise CorruptDataError(f"{path} row {n} has no {', '.join(missing)}: the index is damaged")
            self.path(row, f"{path} row {n}")
        return rows

    def repair(self) -> list[tuple[str, str]]:
        """Cut the torn last line an interrupted writer left in any index or failure list (see
        clap_core.files); for the folder's writer, before it appends. (file, why) for each file cut."""
        return [(name, why) for name in (*INDEX.values(), FAILED) if (why := repair_jsonl(self.root / name))]

    def path(self, row: dict, where: str = "an index row") -> Path:
        """The file of an index row, inside the dataset; a row that names none, or names a path out of the
        folder (absolute, `..`, through a symlink that leaves it), is a CorruptDataError."""
        name = row.get("file")
        if not isinstance(name, str) or not name:
            raise CorruptDataError(f"{where} has no \"file\" (the record's file name): the index is damaged")
        relative = Path(name)
        inside = self.root.resolve()
        if relative.is_absolute() or ".." in relative.parts or not (inside / relative).resolve().is_relative_to(inside):
            raise CorruptDataError(f"{where} names {name!r}, which is not a file inside the dataset {self.root}: "
                                   "refused (a dataset's index only names its own files)")
        return self.root / relative

    def failures(self, kind: str = "episodes") -> list[dict]:
        return [r for r in read_jsonl(self.root / FAILED) if r.get("kind", "episodes") == kind]

    def done(self, kind: str = "episodes") -> set[tuple[str, int]]:
        """(variation id, seed) pairs already settled: indexed records (`drop_damaged` first removes those
        whose file is damaged), and failures (the expert's, or a scene the task cannot lay out; both are
        deterministic for the seed)."""
        kept = {(r["id"], r["seed"]) for r in self.index(kind)}
        return kept | {(r["id"], r["seed"]) for r in self.failures(kind)}

    def damage(self, row: dict, kind: str = "episodes") -> str | None:
        """Why an indexed record's file cannot be trusted (None if it can): missing, not the size it was
        written with (truncated or appended to), or no readable archive (its directory or header is
        damaged). Cheap: nothing is decompressed but the header; damage inside an array with the size
        intact shows when the array is read, as a CorruptDataError naming the file."""
        path = self.path(row)
        if not path.exists():
            return "missing"
        size = path.stat().st_size
        if "bytes" in row and size != row["bytes"]:
            return f"{size} bytes, written with {row['bytes']}"
        try:
            read_archive(path, kind.rstrip("s").replace("_", " "), lambda name: False)
        except CorruptDataError as e:
            return str(e)
        return None

    def drop_damaged(self, kind: str = "episodes") -> list[tuple[str, str]]:
        """Remove the records whose file is damaged from the index (rewritten atomically) and delete their
        files, so that they are recorded again; returns (file, why) for each."""
        rows = self.index(kind)
        damaged = [(row, why) for row in rows if (why := self.damage(row, kind)) is not None]
        if damaged:
            bad = {row["file"] for row, _ in damaged}
            write_jsonl_atomic(self.root / INDEX[kind], [row for row in rows if row["file"] not in bad])
            for row, _ in damaged:
                self.path(row).unlink(missing_ok=True)
        return [(row["file"], why) for row, why in damaged]

    @staticmethod
    def episode_row(episode: Episode) -> dict:
        return {"id": episode.id, "task": episode.task, "variation": episode.variation, "seed": episode.seed,
                "file": episode_filename(episode.id, episode.seed), "instruction": episode.instruction,
                "keyframes": len(episode.keyframes), "observations": len(episode.obs_action)}

    @staticmethod
    def object_scene_row(scene: ObjectScene) -> dict:
        return {"id": scene.id, "task": scene.task, "variation": scene.variation, "seed": scene.seed,
                "file": object_scene_filename(scene.id, scene.seed), "objects": len(scene.objects)}

    def add(self, kind: str, row: dict) -> None:
        self._append(INDEX[kind], row)

    def add_failure(self, kind: str, variation_id: str, seed: int, reason: str) -> None:
        self._append(FAILED, {"kind": kind, "id": variation_id, "seed": seed, "reason": reason})

    def _append(self, name: str, row: dict) -> None:
        append_jsonl(self.root / name, row)

    def __len__(self) -> int:
        return len(self.index())

    def episodes(self) -> Iterator[Episode]:
        layout = self.layout()
        for row in self.index():
            yield read_episode(self.path(row), layout=layout)

    def object_scenes(self) -> Iterator[ObjectScene]:
        layout = self.layout("object_scenes")
        for row in self.index("object_scenes"):
            yield read_object_scene(self.path(row), layout=layout)
