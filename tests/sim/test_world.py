"""The renderer a World draws its images with: TinyRenderer, or PyBullet's EGL plugin where it loads, whose
clients of one process share the OpenGL context made last (clap_core.sim.world)."""

import importlib.util
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from clap_core.errors import UsageError
from clap_core.sim import world as world_module
from clap_core.sim.cameras import CameraConfig, Cameras
from clap_core.sim.robot import Panda
from clap_core.sim.world import World


def new_scene_image(world: World, camera: str) -> np.ndarray:
    world.reset()
    return Cameras(world, Panda(world).id, CameraConfig(32, (camera,))).render(camera).rgb


# A client's disconnect leaves no OpenGL context current: the other clients' next images repeated their last one
# (or segfaulted). In a fresh process, so that a segfault fails this test alone; stdout must stay clean of the
# plugin's banners.
CLOSE_ONE_DRAW_WITH_THE_OTHER = """
import numpy as np
from clap_core.sim.world import World
from tests.sim.test_world import new_scene_image
first, second = World(renderer="egl"), World(renderer="egl")
new_scene_image(first, "front")
left, front = new_scene_image(second, "left_shoulder"), new_scene_image(second, "front")
first.close()
print("left again", np.array_equal(new_scene_image(second, "left_shoulder"), left))
second.close()
third = World(renderer="egl")  # the last one closed, a new one starts afresh
print("front again", np.array_equal(new_scene_image(third, "front"), front))
"""


def test_an_egl_client_closes_without_breaking_the_others(egl):
    done = subprocess.run([sys.executable, "-c", CLOSE_ONE_DRAW_WITH_THE_OTHER], capture_output=True, text=True,
                          timeout=120, cwd=Path(__file__).parents[2])
    assert done.returncode == 0, done.stderr[-2000:]
    assert done.stdout.splitlines() == ["left again True", "front again True"]


def test_an_egl_scene_older_than_the_newest_client_is_reloaded_before_it_is_drawn(egl):
    first = World(renderer="egl")
    alone = new_scene_image(first, "front")
    robot = first.bodies["robot"]
    second = World(renderer="egl")  # its context is now the one first draws with, and first's shapes are not in it
    with pytest.raises(RuntimeError, match="reset"):
        Cameras(first, robot, CameraConfig(32, ("front",))).render("front")
    assert np.array_equal(new_scene_image(first, "front"), alone)
    second.close()
    first.close()


@pytest.mark.skipif(importlib.util.find_spec("triton") is None, reason="no triton here")
def test_models_load_after_an_egl_client(egl):
    """Mesa's LLVM, loaded with the EGL plugin, crashed triton's import (torch's compiler, which transformers'
    models load): an evaluation's policy is built after its renderer was checked."""
    script = "from clap_core.sim.world import World; World(renderer='egl').close(); import triton; print('imported')"
    done = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True, timeout=120,
                          cwd=Path(__file__).parents[2])
    assert done.returncode == 0 and done.stdout.splitlines() == ["imported"], done.stderr[-2000:]


def test_an_egl_plugin_that_does_not_load_is_a_usage_error(monkeypatch):
    monkeypatch.setattr(world_module.pb, "loadPlugin", lambda *args, **kwargs: -1)
    with pytest.raises(UsageError, match="the egl renderer does not load here.*--renderer tiny"):
        World(renderer="egl")


def test_an_unknown_renderer_is_refused():
    with pytest.raises(UsageError, match="unknown renderer 'opengl'; available: tiny"):
        World(renderer="opengl")
