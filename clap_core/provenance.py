"""What a result was made with, recorded in every run's, evaluation's and dataset's config: the package version,
the git commit of the source it ran from (and whether that source had uncommitted changes), and data paths
written so that the folder still reads right when the working directory moves with it."""

from __future__ import annotations

import subprocess
from functools import lru_cache
from pathlib import Path

from . import __version__

_SOURCE = Path(__file__).resolve().parent.parent  # the folder holding clap_core (a checkout, or site-packages)


def _git(*args: str) -> str | None:
    try:
        done = subprocess.run(["git", "-C", str(_SOURCE), *args], capture_output=True, text=True, timeout=10)
    except (OSError, subprocess.SubprocessError):  # no git, or it hung
        return None
    return done.stdout.strip() if done.returncode == 0 else None


@lru_cache(maxsize=1)
def provenance() -> dict:
    """{version, git_commit, git_dirty}: the commit is None when the code does not run from a git checkout of
    this project (an installed wheel), dirty whether tracked files differ from it."""
    top = _git("rev-parse", "--show-toplevel")
    if top is None or Path(top).resolve() != _SOURCE:  # not a checkout, or the code merely lies inside another repo
        return {"version": __version__, "git_commit": None, "git_dirty": None}
    status = _git("status", "--porcelain", "--untracked-files=no")
    return {"version": __version__, "git_commit": _git("rev-parse", "HEAD"),
            "git_dirty": None if status is None else status != ""}


def recorded_path(path: Path | str | None) -> str | None:
    """A path as a config records it: relative to the working directory when it lies under it (a project
    folder moved or cloned elsewhere still reads right), else absolute."""
    if path is None:
        return None
    absolute = Path(path).resolve()
    try:
        return str(absolute.relative_to(Path.cwd().resolve()))
    except ValueError:
        return str(absolute)
