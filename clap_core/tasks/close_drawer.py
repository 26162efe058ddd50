"""close_drawer (L3): push shut the bottom drawer of the training chest, which stands open at the start."""

from __future__ import annotations

from .base import LanguagePlan
from .open_drawer import OpenDrawer, handle_approach
from .registry import register
from .skills import keyframe

START_OPENING = (0.12, 0.18)  # m out at the start
SHUT = 0.015  # m out at most: success
PRE_PUSH = 0.06  # m before the handle along the approach
FINGERTIP = 0.012  # m the closed fingertips reach beyond the grasp point along the approach
LOW = 0.02  # m below the handle's centre the fingertips aim
OVERSHOOT = 0.005  # m pushed past the closed position, against the drawer's stop


@register
class CloseDrawer(OpenDrawer):
    name = "close_drawer"
    variations = {0: "bottom"}

    def instructions(self):
        d = self.param
        return [f"close the {d} drawer", f"push the {d} drawer shut", f"slide the open {d} drawer closed",
                f"push the {d} drawer back into the cabinet", f"shut the {d} drawer of the cabinet"]

    def plan(self):
        d = self.param
        return LanguagePlan(((f"move to the handle of the {d} drawer", f"push the {d} drawer shut"),))

    def build(self, env, rng):
        super().build(env, rng)
        self.cabinet.set_opening(self.drawer, rng.uniform(*START_OPENING))

    def success(self, env):
        return self.cabinet.opening(self.drawer) < SHUT

    def expert(self, env):
        """The closed fingertips push the handle's face straight in, the hand held as it takes the handle: the
        front itself is out of reach, the hand (21 cm wide) would meet the handle before the fingers met the
        front beside it."""
        cabinet, drawer = self.cabinet, self.drawer
        grip, pull, approach, quat = handle_approach(cabinet, drawer)
        # the low part of the handle's face: the fingers' upper sides touch first, and the hand above them
        # stays below the next drawer's handle
        _, rot = cabinet.drawer_frame(drawer)
        face = grip + cabinet.spec.handle.thickness / 2 * pull - LOW * rot[:, 2]
        contact = face - FINGERTIP * approach
        objects = {f"{self.param} drawer handle": grip}
        reach, push = self.plan().steps
        yield keyframe(contact - PRE_PUSH * approach, quat, False, reach, objects)
        travel = cabinet.opening(drawer) + OVERSHOOT
        yield keyframe(contact - travel * pull, quat, False, push, objects, ignore_collisions=True)
