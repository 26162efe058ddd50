"""Silencing C code that prints: pybullet's build banner on import, its EGL plugin's OpenGL banner and vendor
lines, which would fill a command's output or log."""

from __future__ import annotations

import contextlib
import os
import sys


@contextlib.contextmanager
def silenced_output():
    """Nothing on this process's stdout and stderr inside, C code's included; an exception raised inside is
    still shown, after the streams are restored."""
    sys.stdout.flush()
    sys.stderr.flush()
    saved = [os.dup(1), os.dup(2)]
    null = os.open(os.devnull, os.O_WRONLY)
    try:
        os.dup2(null, 1)
        os.dup2(null, 2)
        yield
    finally:
        os.dup2(saved[0], 1)
        os.dup2(saved[1], 2)
        for fd in (*saved, null):
            os.close(fd)
