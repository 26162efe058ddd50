"""Core library of clap: simulator, tasks, data, geometry, models, policies and evaluation."""

import os
import sys


def _import_pybullet_quietly():
    """pybullet prints its build time on import; keep command output clean. An import error is still
    raised (and shown) after the streams are restored."""
    sys.stdout.flush()
    sys.stderr.flush()
    saved = {fd: os.dup(fd) for fd in (1, 2)}
    try:
        with open(os.devnull, "w") as devnull:
            for fd in saved:
                os.dup2(devnull.fileno(), fd)
            import pybullet  # noqa: F401
    finally:
        for fd, copy in saved.items():
            os.dup2(copy, fd)
            os.close(copy)


_import_pybullet_quietly()

__version__ = "0.1.0"
