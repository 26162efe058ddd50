"""The few file operations every part writes results with: atomic JSON files and append-only JSON lines.

An append that is interrupted leaves at most a partial last line, which `read_jsonl` drops (the record is
written again by the resumed run); a bad line anywhere else is corruption and an error naming the file."""

from __future__ import annotations

import json
import os
from pathlib import Path

from .errors import CorruptDataError


def write_json_atomic(path: Path, obj) -> None:
    path = Path(path)
    tmp = path.with_name(f".{path.name}.{os.getpid()}.tmp")
    tmp.write_text(json.dumps(obj, indent=2))
    os.replace(tmp, path)


def read_jsonl(path: Path) -> list[dict]:
    path = Path(path)
    if not path.exists():
        return []
    lines = path.read_text().splitlines()
    rows = []
    for n, line in enumerate(lines, 1):
        if not line.strip():
            continue
        try:
            rows.append(json.loads(line))
        except json.JSONDecodeError:
            if n == len(lines):
                break
            raise CorruptDataError(f"{path} line {n} is not valid JSON") from None
    return rows


def append_jsonl(path: Path, row: dict, sync: bool = True) -> None:
    """One line, flushed (and fsynced unless `sync` is False: frequent, cheap-to-lose lines like losses)."""
    with open(path, "a") as f:
        f.write(json.dumps(row) + "\n")
        f.flush()
        if sync:
            os.fsync(f.fileno())
