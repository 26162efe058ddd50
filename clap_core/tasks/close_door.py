"""close_door: the training door stands open; hold its lever down, push the door shut along its arc and
let the lever spring back so that the latch holds the door."""

from __future__ import annotations

import numpy as np

from .base import LanguagePlan
from .hinge_motion import release_part
from .open_door import DoorTask, OpenDoor
from .registry import register

CLOSED_TOLERANCE = 0.1  # rad: the leaf this near its closed angle (0) counts as shut
INITIAL_ANGLE = (np.radians(40.0), np.radians(65.0))


@register
class CloseDoor(DoorTask):
    """L3 other action on a trained part. Pushing the leaf alone would stop it against the latch (the
    cam's foot meets the frame post about 7 degrees from shut), so the expert shuts it with the lever
    held down, as a person does who closes a door quietly."""

    name = "close_door"
    variations = dict(OpenDoor.variations)
    initial_angle = INITIAL_ANGLE
    swing_to = 0.0

    def instructions(self):
        return ["close the door", "push the door shut", "swing the door closed",
                "hold the door handle down and push the door shut"]

    def plan(self):
        return LanguagePlan((("move in front of the door handle", "grasp the door handle",
                              "push the door handle down", "push the door closed", "let go of the door handle"),))

    def success(self, env):
        return self.door.angle(env.world) < CLOSED_TOLERANCE

    def expert(self, env):
        reach, grasp, press, push, release = self.plan().steps
        held = yield from self.work_lever(env, (reach, grasp, press, push))
        yield from release_part(*held, release, self._handle_objects(env))
