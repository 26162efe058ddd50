"""One writer per folder: `clap collect` on a dataset folder, a training run on its run folder and `clap
evaluate` on its results folder hold the folder's lock while they write (and only they repair what an
interrupted writer left). A second writer is refused with one line naming the folder and the process that
holds it. Readers take no lock and change nothing.

    with FolderLock(run_dir, "run folder"):     # UsageError (exit 2) if another process holds it
        ...

The lock is an fcntl lock on FOLDER/.clap.lock, which holds the pid of its holder; the kernel drops it when
the holder exits, however it ends (a kill -9 included), so a stale lock file never blocks anyone. The file
stays behind (removing it would race with a process that has just opened it).

Taking the lock is also where a folder from someone else is checked before anything is written to it: a link
anywhere inside it (a file or a folder; writers would follow it out) is refused, and so is a folder that holds
another command's work (a training run's --out over an evaluation's results, and every other pairing)."""

from __future__ import annotations

import fcntl
import os
from pathlib import Path

from .errors import UsageError
from .files import open_inside, writing

LOCK_FILE = ".clap.lock"
# what each writer's folder holds that no other writer's does
MARKERS = {"dataset folder": ("meta.json", "episodes.jsonl", "object_scenes.jsonl"),
           "results folder": ("results.jsonl",),
           "run folder": ("metrics.jsonl", "model")}


def check_not_link(path: Path, folder: Path, what: str) -> None:
    """UsageError if `path`, inside `folder`, is a link (which could lead anywhere)."""
    if path.is_symlink():
        raise UsageError(f"{what} {folder} holds a link, {path}: a folder's files are read and written only inside "
                         "it; remove the link or choose another folder")


def check_no_links(folder: Path, what: str) -> None:
    """UsageError naming the first link found inside `folder` (walked without following links)."""
    for root, dirs, files in os.walk(folder):
        for name in (*dirs, *files):
            check_not_link(Path(root) / name, folder, what)


def check_kind(folder: Path, what: str) -> None:
    """UsageError if `folder` holds another kind of writer's work than `what`."""
    for kind, markers in MARKERS.items():
        found = next((m for m in markers if (folder / m).exists()), None)
        if kind != what and found is not None:
            raise UsageError(f"{folder} holds a {kind} ({folder / found}), not a {what}: choose another folder")


class FolderBusyError(UsageError):
    pass


class FolderLock:
    def __init__(self, folder: Path | str, what: str = "folder"):
        self.folder, self.what = Path(folder), what
        self._file = None

    @property
    def path(self) -> Path:
        return self.folder / LOCK_FILE

    def acquire(self) -> "FolderLock":
        """Take the lock (the folder must exist); refused at once, never waited for, when it is held."""
        if self._file is not None:
            return self
        check_no_links(self.folder, self.what)
        if self.what in MARKERS:
            check_kind(self.folder, self.what)
        try:
            f = open_inside(self.path, "a+")
        except OSError as e:
            raise UsageError(f"{self.what} {self.folder} cannot be written ({self.path}: {e.strerror or e})") from None
        try:
            fcntl.flock(f.fileno(), fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            f.seek(0)
            holder = f.read().strip()
            f.close()
            by = f"process {holder}" if holder.isdigit() else "another process"
            raise FolderBusyError(f"{self.what} {self.folder} is locked by {by} (lock file {self.path}): one "
                                  "writer per folder; wait for it to finish or choose another folder") from None
        with writing(self.path):
            f.truncate(0)
            f.write(f"{os.getpid()}\n")
            f.flush()
        self._file = f
        return self

    def release(self) -> None:
        if self._file is not None:
            self._file.close()  # closing drops the lock
            self._file = None

    @property
    def held(self) -> bool:
        return self._file is not None

    def __enter__(self) -> "FolderLock":
        return self.acquire()

    def __exit__(self, *exc) -> None:
        self.release()
