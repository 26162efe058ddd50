"""push_button: press the button of the named colour down.

As RLBench's: the colour is on the button's square base, the cap on top is red in every variation (so red
is never a base colour), and the base is turned within 45 degrees of facing the robot."""

from __future__ import annotations

import numpy as np

from ..sim.assets import link_index, load_urdf
from ..sim.assets.objects import BUTTON_TRAVEL, button_urdf
from ..sim.transforms import quat_from_yaw, top_down_quat
from .base import Keyframe, LanguagePlan, Task
from .colors import rgba
from .registry import register
from .scene import sample_positions
from .skills import keyframe, up

BUTTON_ROOM = 0.05  # the square base's half diagonal, whatever its turn
PRESSED = -0.6 * BUTTON_TRAVEL  # a cap this far down counts as pressed


def add_button(env, name: str, colour: str, position, rng: np.random.Generator) -> int:
    """A button with a `colour` base, turned at random, facing the robot within 45 degrees; returns the index
    of its cap link."""
    quat = quat_from_yaw(rng.uniform(-np.pi / 4, np.pi / 4))
    body = load_urdf(env.world, button_urdf(rgba(colour)), tuple(position), tuple(quat), fixed=True)
    env.world.add(name, body, f"button with the {colour} base")
    return link_index(env.world, body, "cap")


def is_pressed(env, button: str, cap: int) -> bool:
    return env.world.joint_position(button, cap) < PRESSED


def cap_top(env, button: str, cap: int) -> np.ndarray:
    lo, hi = env.world.aabb(button, cap)
    return np.array([(lo[0] + hi[0]) / 2, (lo[1] + hi[1]) / 2, hi[2]])


def press(top, steps: tuple[str, str], objects, subtask: int = 0) -> list[Keyframe]:
    """Move above the cap's `top` with the fingers closed, then push the cap down by its full travel."""
    quat = top_down_quat(0.0)
    move, push = steps
    return [keyframe(up(top, 0.08), quat, False, move, objects, subtask=subtask),
            keyframe(up(top, -BUTTON_TRAVEL), quat, False, push, objects, ignore_collisions=True, subtask=subtask)]


def press_steps(colour: str) -> tuple[str, str]:
    return (f"move above the button with the {colour} base", f"press the button with the {colour} base down")


@register
class PushButton(Task):
    name = "push_button"
    variations = {0: "maroon", 3: "navy", 4: "yellow", 13: "azure", 15: "rose", 17: "white"}

    def instructions(self):
        c = self.param
        # GemBench's four, then paraphrases of this project's
        return [f"push the {c} button", f"push down the {c} button", f"press the button with the {c} base",
                f"press the {c} button", f"press down on the button whose base is {c}", f"go and press the {c} button"]

    def plan(self):
        return LanguagePlan((press_steps(self.param),))

    def build(self, env, rng):
        (pos,) = sample_positions(rng, [BUTTON_ROOM])
        self.cap = add_button(env, "button", self.param, pos, rng)

    def success(self, env):
        return is_pressed(env, "button", self.cap)

    def expert(self, env):
        top = cap_top(env, "button", self.cap)
        yield from press(top, self.plan().steps, {f"button with the {self.param} base": top})
