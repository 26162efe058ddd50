"""One writer per folder: `clap collect` on a dataset folder, a training run on its run folder and `clap
evaluate` on its results folder hold the folder's lock while they write (and only they repair what an
interrupted writer left). A second writer is refused with one line naming the folder and the process that
holds it. Readers take no lock and change nothing.

    with FolderLock(run_dir, "run folder"):     # UsageError (exit 2) if another process holds it
        ...

The lock is an fcntl lock on FOLDER/.clap.lock, which holds the pid of its holder; the kernel drops it when
the holder exits, however it ends (a kill -9 included), so a stale lock file never blocks anyone. The file
stays behind (removing it would race with a process that has just opened it)."""

from __future__ import annotations

import fcntl
import os
from pathlib import Path

from .errors import UsageError
from .files import writing

LOCK_FILE = ".clap.lock"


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
        try:
            f = open(self.path, "a+")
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
