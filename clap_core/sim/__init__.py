"""PyBullet world, Franka Panda, RGB-D cameras, motion planner and procedural assets."""

import os
import sys


def _import_pybullet_quietly():
    """pybullet prints its build time to the C stdout on import; keep command output clean."""
    sys.stdout.flush()
    saved = os.dup(1)
    try:
        with open(os.devnull, "w") as devnull:
            os.dup2(devnull.fileno(), 1)
            import pybullet  # noqa: F401
    finally:
        os.dup2(saved, 1)
        os.close(saved)


_import_pybullet_quietly()
