"""push_button: press the button of the named colour down."""

from __future__ import annotations

import numpy as np

from ..sim.assets import link_index, load_urdf
from ..sim.assets.objects import BUTTON_TRAVEL, button_urdf
from ..sim.transforms import quat_from_yaw, top_down_quat
from .base import LanguagePlan, Task
from .colors import rgba
from .registry import register
from .scene import sample_positions
from .skills import keyframe, up


@register
class PushButton(Task):
    name = "push_button"
    variations = {0: "maroon", 3: "navy", 4: "yellow", 13: "azure", 15: "rose", 17: "white"}

    def instructions(self):
        c = self.param
        return [f"push the {c} button", f"press the {c} button", f"push down the {c} button",
                f"press down on the {c} button", f"go and press the {c} button"]

    def plan(self):
        c = self.param
        return LanguagePlan(((f"move above the {c} button", f"press the {c} button down"),))

    def build(self, env, rng):
        (pos,) = sample_positions(rng, [0.05])
        quat = quat_from_yaw(rng.uniform(-np.pi / 4, np.pi / 4))
        body = load_urdf(env.world, button_urdf(rgba(self.param)), tuple(pos), tuple(quat), fixed=True)
        env.world.add("button", body)
        self.cap = link_index(env.world, body, "cap")

    def _cap_top(self, env) -> np.ndarray:
        lo, hi = env.world.aabb("button", self.cap)
        return np.array([(lo[0] + hi[0]) / 2, (lo[1] + hi[1]) / 2, hi[2]])

    def success(self, env):
        return env.world.joint_position("button", self.cap) < -0.6 * BUTTON_TRAVEL

    def expert(self, env):
        top = self._cap_top(env)
        objects = {f"{self.param} button": top}
        quat = top_down_quat(0.0)
        move, press = self.plan().steps
        yield keyframe(up(top, 0.08), quat, False, move, objects)
        yield keyframe(up(top, -BUTTON_TRAVEL), quat, False, press, objects, ignore_collisions=True)
