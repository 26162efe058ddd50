"""Compressed .npz archives of named arrays plus a JSON header, written atomically and read with
validation: the storage under episode files and object-scene files."""

from __future__ import annotations

import json
import os
import zipfile
from pathlib import Path
from typing import Callable

import numpy as np

from ..errors import CorruptDataError
from ..files import writing

FORMAT_VERSION = 1


def write_archive(path: Path, arrays: dict[str, np.ndarray], meta: dict) -> None:
    """A temporary file in the same folder, renamed once complete: never a half-written file that looks whole."""
    path = Path(path)
    header = {"format_version": FORMAT_VERSION} | meta
    payload = dict(arrays, meta=np.frombuffer(json.dumps(header).encode(), dtype=np.uint8))
    tmp = path.with_name(f".{path.name}.{os.getpid()}.tmp")
    try:
        with writing(path):
            path.parent.mkdir(parents=True, exist_ok=True)
            with open(tmp, "wb") as f:
                np.savez_compressed(f, **payload)
            os.replace(tmp, path)
    finally:
        tmp.unlink(missing_ok=True)


def read_archive(path: Path, kind: str, select: Callable[[str], bool] | None = None
                 ) -> tuple[dict[str, np.ndarray], dict]:
    """The arrays whose names pass `select` (all by default: each is decompressed only when read) and the
    header; any damage is a CorruptDataError naming the file (`kind` says what it is)."""
    path = Path(path)
    if not path.exists():
        raise CorruptDataError(f"{kind} file {path} is missing")
    try:
        with np.load(path, allow_pickle=False) as data:
            meta = json.loads(bytes(data["meta"]).decode())
            if meta.get("format_version") != FORMAT_VERSION:
                raise CorruptDataError(f"{kind} file {path} has format version {meta.get('format_version')}, "
                                       f"this clap reads version {FORMAT_VERSION}")
            arrays = {k: data[k] for k in data.files if k != "meta" and (select is None or select(k))}
    except CorruptDataError:
        raise
    except (zipfile.BadZipFile, EOFError, OSError, ValueError, KeyError, json.JSONDecodeError) as e:
        raise CorruptDataError(f"{kind} file {path} is corrupt or truncated ({type(e).__name__}: {e})") from None
    return arrays, meta
