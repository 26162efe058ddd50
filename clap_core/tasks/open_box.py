"""open_box and open_box2: take the tab on the front edge of the box's lid and swing the lid up around its
back hinge. `LiddedBoxTask` holds what the box tasks share (close_box, take_shoes_out_of_box).

As RLBench's: success is the lid turned past 90 degrees, and the box's yaw is drawn from +-22.5 degrees.
Its place is drawn from a region nearer the robot than RLBench's whole workspace, and redrawn (with the
yaw) until the expert's keyframes have motion plans, as RLBench redraws infeasible placements."""

from __future__ import annotations

from typing import ClassVar

import numpy as np

from ..sim.assets.box_lid import BoxParams, LiddedBox, load_lidded_box
from ..sim.transforms import gripper_quat, matrix_from_quat
from ..sim.world import TABLE_HEIGHT
from .base import Keyframe, LanguagePlan, Task
from .hinge_motion import (MAX_ARC_STEP, arc_keyframes, grasp_part, grasp_reachable, place_feasibly, pose_on_link,
                           release_part, revolute_axis)
from .registry import register

OPEN_ANGLE = np.radians(90.0)  # success: the lid turned past upright, RLBench's open_box threshold
LIFT_TO = np.radians(105.0)  # past upright: let go, the lid would fall back onto its stop, not shut
TAB_GRIP_DEPTH = 0.015  # grasp point in from the tab's outer end: the hand stays clear of the lid's edge

# The instance open_box2 generalises to: deeper, narrower and lower, a thicker lid, a round pull instead of
# the flat tab, other colours.
BOX2 = BoxParams(size=(0.24, 0.20, 0.10), lid_thickness=0.024, lid_overhang=0.01, tab_size=(0.055, 0.044, 0.010),
                 tab_shape="round", body_rgba=(0.60, 0.20, 0.14, 1.0), lid_rgba=(0.90, 0.82, 0.62, 1.0),
                 tab_rgba=(0.80, 0.80, 0.84, 1.0))


class LiddedBoxTask(Task):
    """A box with a hinged lid on the table, turned towards the robot; the expert works the lid by its tab."""

    placement: ClassVar[tuple[tuple[float, float], tuple[float, float]]] = ((0.18, -0.20), (0.34, 0.20))
    max_yaw: ClassVar[float] = np.radians(22.5)  # RLBench's open_box, close_box, take_shoes_out_of_box: +-pi/8
    initial_angle: ClassVar[tuple[float, float]] = (0.0, 0.0)  # how far the lid starts open, rad
    box: LiddedBox

    @property
    def box_params(self) -> BoxParams:
        return self.param

    def build(self, env, rng):
        def load():
            self.box = self.load_placed_box(env, rng)
            return self.box.body, self.box.lid

        place_feasibly(env, self, rng, "box", load, self.initial_angle)

    def load_placed_box(self, env, rng) -> LiddedBox:
        """The box at a seeded place (its bottom centre) and yaw, shut."""
        (x0, y0), (x1, y1) = self.placement
        position = (rng.uniform(x0, x1), rng.uniform(y0, y1), TABLE_HEIGHT)
        return load_lidded_box(env.world, self.box_params, position, rng.uniform(-self.max_yaw, self.max_yaw))

    def tab_side(self, env) -> float:
        """The side of the lid (+1: +y of its frame) to come at the tab from: the one that faces the robot's
        centre line, so that the arm does not reach across, unless only the other one is within reach
        (a raised lid, turned, near the centre line)."""
        lid_origin, lid_quat = env.world.pose(self.box.body, self.box.lid)
        tab = lid_origin + matrix_from_quat(lid_quat) @ self.box_params.tab_point(0.0)
        facing = -1.0 if tab[1] >= 0 else 1.0
        return facing if grasp_reachable(env, *self.tab_grasp(env, facing)) else -facing

    def tab_grasp(self, env, side: float) -> tuple[np.ndarray, np.ndarray]:
        """The grasp on the tab from the lid's `side`, level, the fingers pinching the tab from above and
        below. Turning the lid then only rolls the hand about its approach axis (the Panda's last joint); a
        grasp from the front would pitch the wrist by the lid's angle, out of the Panda's reach this low."""
        grasp_in_lid = gripper_quat((0.0, -side, 0.0), (0.0, 0.0, side))
        return pose_on_link(env.world, self.box.body, self.box.lid, self.box_params.tab_point(TAB_GRIP_DEPTH),
                            grasp_in_lid)

    def _lid_objects(self, env, side: float) -> dict[str, np.ndarray]:
        return {"box lid": self.tab_grasp(env, side)[0]}

    def take_tab(self, env, side: float, steps: tuple[str, str], subtask: int = 0) -> list[Keyframe]:
        return grasp_part(*self.tab_grasp(env, side), steps, self._lid_objects(env, side), subtask=subtask)

    def swing_lid(self, env, side: float, to_angle: float, step: str, max_step: float = MAX_ARC_STEP,
                  subtask: int = 0) -> list[Keyframe]:
        """Carry the held tab, and the lid with it, around the hinge to `to_angle`."""
        world, box = env.world, self.box
        return arc_keyframes(revolute_axis(world, box.body, box.lid), *self.tab_grasp(env, side), box.angle(world),
                             to_angle, step, self._lid_objects(env, side), max_step=max_step, subtask=subtask)

    def let_go_of_tab(self, env, side: float, step: str, subtask: int = 0) -> list[Keyframe]:
        return release_part(*self.tab_grasp(env, side), step, self._lid_objects(env, side), subtask=subtask)


@register
class OpenBox(LiddedBoxTask):
    name = "open_box"
    variations = {0: BoxParams()}

    def instructions(self):
        return ["open the box", "lift the lid of the box open", "open the box's lid",
                "grasp the lid of the box and swing it open"]

    def plan(self):
        return LanguagePlan((("move in front of the box lid", "grasp the edge of the lid", "lift the lid open"),))

    def success(self, env):
        return self.box.angle(env.world) > OPEN_ANGLE

    def expert(self, env):
        reach, grasp, lift = self.plan().steps
        side = self.tab_side(env)
        yield from self.take_tab(env, side, (reach, grasp))
        yield from self.swing_lid(env, side, LIFT_TO, lift)


@register
class OpenBox2(OpenBox):
    """L3 new instance: the same task on a box of other size, lid, tab and colours."""

    name = "open_box2"
    variations = {0: BOX2}
