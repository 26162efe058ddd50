"""The few file operations every part writes results with: atomic JSON files and append-only JSON lines.

An append that is interrupted leaves at most a torn last line (the bytes after the last newline). Readers
skip it; the writer of a folder cuts it off (`repair_jsonl`) before it appends, so the next line never lands
on the torn one and the record is written again by the resumed run. A bad line anywhere else is corruption
and an error naming the file. A write that fails (a full disk, a folder taken away) is a ClapError naming
the file, not a traceback."""

from __future__ import annotations

import contextlib
import json
import os
from pathlib import Path

from .errors import ClapError, CorruptDataError


def _write_errors() -> tuple[type[Exception], ...]:
    from safetensors import SafetensorError  # what a failed write of weights raises: no OSError

    return OSError, SafetensorError


@contextlib.contextmanager
def writing(path: Path):
    """OSError (or safetensors' error) while writing `path` -> ClapError("could not write PATH: why"), one line
    for the user."""
    try:
        yield
    except _write_errors() as e:  # evaluated only once something is raised: safetensors is imported then
        raise ClapError(f"could not write {path}: {getattr(e, 'strerror', None) or e}") from None


def _no_follow(path, flags):
    return os.open(path, flags | os.O_NOFOLLOW, 0o666)


def open_inside(path: Path, mode: str):
    """`open(path, mode)` that refuses a link as the file itself (OSError ELOOP), for files written in place
    (locks, appended lines): the folder's own links are refused when its lock is taken (folder_lock)."""
    return open(path, mode, opener=_no_follow)


def write_json_atomic(path: Path, obj) -> None:
    path = Path(path)
    tmp = path.with_name(f".{path.name}.{os.getpid()}.tmp")
    try:
        with writing(path):
            tmp.write_text(json.dumps(obj, indent=2))
            os.replace(tmp, path)
    finally:
        tmp.unlink(missing_ok=True)


def write_jsonl_atomic(path: Path, rows: list[dict]) -> None:
    """Rewrite a JSON-lines file whole (a temporary file renamed over it)."""
    path = Path(path)
    tmp = path.with_name(f".{path.name}.{os.getpid()}.tmp")
    try:
        with writing(path):
            tmp.write_text("".join(json.dumps(row) + "\n" for row in rows))
            os.replace(tmp, path)
    finally:
        tmp.unlink(missing_ok=True)


def read_jsonl(path: Path) -> list[dict]:
    path = Path(path)
    if not path.exists():
        return []
    if not path.is_file():  # e.g. a link to a device, which reads without end
        raise CorruptDataError(f"{path} is not a regular file")
    lines = path.read_text().splitlines()
    rows = []
    for n, line in enumerate(lines, 1):
        if not line.strip():
            continue
        try:
            row = json.loads(line)
        except json.JSONDecodeError:
            if n == len(lines):
                break
            raise CorruptDataError(f"{path} line {n} is not valid JSON") from None
        if not isinstance(row, dict):
            raise CorruptDataError(f"{path} line {n} is not a JSON object")
        rows.append(row)
    return rows


def _torn_tail(f) -> int | None:
    """Where the torn last line of an open binary file starts (None when it ends with a newline or is empty)."""
    size = os.fstat(f.fileno()).st_size
    if size == 0:  # also a character device such as /dev/full
        return None
    f.seek(size - 1)
    if f.read(1) == b"\n":
        return None
    block = 1 << 16
    position = size
    while position > 0:  # the last newline, read backwards a block at a time
        start = max(0, position - block)
        f.seek(start)
        found = f.read(position - start).rfind(b"\n")
        if found >= 0:
            return start + found + 1
        position = start
    return 0


def repair_jsonl(path: Path) -> str | None:
    """Cut off a torn last line (an interrupted append); why the file changed, to report once, or None.
    For the folder's writer, before its first append."""
    path = Path(path)
    if not path.is_file():
        return None
    with writing(path), open_inside(path, "r+b") as f:
        start = _torn_tail(f)
        if start is None:
            return None
        f.truncate(start)
    return "a torn last line (an interrupted write) was cut off"


def append_jsonl(path: Path, row: dict, sync: bool = True) -> None:
    """One line, flushed (and fsynced unless `sync` is False: frequent, cheap-to-lose lines like losses).
    A torn last line left by an earlier interrupted append is cut off first, never appended to."""
    path = Path(path)
    with writing(path), open_inside(path, "a+b") as f:  # reads anywhere, writes at the end
        start = _torn_tail(f)
        if start is not None:
            f.truncate(start)
        f.write((json.dumps(row) + "\n").encode())
        f.flush()
        if sync:
            os.fsync(f.fileno())
