"""A dataset folder: `meta.json` (format version, the resolved collection config), `episodes.jsonl`
(one line per kept episode), `failed.jsonl` (expert failures, with the reason) and the episode files."""

from __future__ import annotations

import json
import os
from pathlib import Path
from typing import Iterator

from ..errors import ClapError, CorruptDataError
from .archive import FORMAT_VERSION
from .episode import Episode, episode_filename, read_episode

META, INDEX, FAILED = "meta.json", "episodes.jsonl", "failed.jsonl"


def write_json_atomic(path: Path, obj) -> None:
    tmp = path.with_name(f".{path.name}.{os.getpid()}.tmp")
    tmp.write_text(json.dumps(obj, indent=2))
    os.replace(tmp, path)


def _read_jsonl(path: Path) -> list[dict]:
    if not path.exists():
        return []
    rows = []
    for n, line in enumerate(path.read_text().splitlines(), 1):
        if not line.strip():
            continue
        try:
            rows.append(json.loads(line))
        except json.JSONDecodeError:
            # an interrupted append leaves at most a partial last line; anything else is damage
            if n == len(path.read_text().splitlines()):
                break
            raise CorruptDataError(f"{path} line {n} is not valid JSON") from None
    return rows


class Dataset:
    """Opens an existing dataset folder or creates one. Appends to the index are single lines written
    by one process (the collector's main process), so an interrupted run loses at most that line."""

    def __init__(self, root: Path | str):
        self.root = Path(root)

    @classmethod
    def create(cls, root: Path | str, config: dict) -> "Dataset":
        ds = cls(root)
        ds.root.mkdir(parents=True, exist_ok=True)
        meta_path = ds.root / META
        if meta_path.exists():
            existing = ds.meta()
            if existing["config"].get("image_size") != config.get("image_size") or \
                    existing["config"].get("cameras") != config.get("cameras"):
                raise ClapError(f"{ds.root} holds a dataset collected with other camera settings "
                                f"({existing['config'].get('image_size')} px); use another folder")
        else:
            write_json_atomic(meta_path, {"format_version": FORMAT_VERSION, "config": config})
        return ds

    def meta(self) -> dict:
        path = self.root / META
        if not path.exists():
            raise ClapError(f"{self.root} is not a clap dataset (no {META})")
        try:
            meta = json.loads(path.read_text())
        except json.JSONDecodeError:
            raise CorruptDataError(f"{path} is not valid JSON") from None
        if meta.get("format_version") != FORMAT_VERSION:
            raise CorruptDataError(f"{path}: format version {meta.get('format_version')}, expected {FORMAT_VERSION}")
        return meta

    def index(self) -> list[dict]:
        return _read_jsonl(self.root / INDEX)

    def failures(self) -> list[dict]:
        return _read_jsonl(self.root / FAILED)

    def done(self) -> set[tuple[str, int]]:
        """(variation id, seed) pairs already settled: kept episodes whose file exists, and expert failures."""
        kept = {(r["id"], r["seed"]) for r in self.index() if (self.root / r["file"]).exists()}
        return kept | {(r["id"], r["seed"]) for r in self.failures()}

    @staticmethod
    def index_row(episode: Episode) -> dict:
        return {"id": episode.id, "task": episode.task, "variation": episode.variation, "seed": episode.seed,
                "file": episode_filename(episode.id, episode.seed), "instruction": episode.instruction,
                "keyframes": len(episode.keyframes), "observations": len(episode.obs_action)}

    def add(self, row: dict) -> None:
        self._append(INDEX, row)

    def add_failure(self, variation_id: str, seed: int, reason: str) -> None:
        self._append(FAILED, {"id": variation_id, "seed": seed, "reason": reason})

    def _append(self, name: str, row: dict) -> None:
        with open(self.root / name, "a") as f:
            f.write(json.dumps(row) + "\n")
            f.flush()
            os.fsync(f.fileno())

    def __len__(self) -> int:
        return len(self.index())

    def episodes(self) -> Iterator[Episode]:
        self.meta()
        for row in self.index():
            yield read_episode(self.root / row["file"])
