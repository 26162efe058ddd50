"""A desk lamp generated from parameters: a base with a push-button switch, a post, an arm reaching
forwards (+x), a flared shade at its end and a bulb under the shade.

Links: `base` (the foot and the switch housing), `stand` (post and arm), `shade`, `bulb` (its own link so
that its colour can change when the lamp lights) and `switch` (the button cap, on a prismatic joint that
travels BUTTON_TRAVEL down, held where it is pushed by joint friction, like push_button's button).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .ring import ring_shapes
from .objects import BUTTON_TRAVEL
from .urdf import Joint, Link, Rgba, Shape, urdf_text

BULB_OFF: Rgba = (0.5, 0.5, 0.47, 1.0)  # unlit frosted glass
BULB_LIT: Rgba = (1.0, 0.95, 0.35, 1.0)  # glowing warm yellow


@dataclass(frozen=True)
class LampGeometry:
    foot: tuple[float, float, float] = (0.20, 0.11, 0.025)  # the base box
    post_x: float = 0.0  # where the post stands on the foot
    post_radius: float = 0.011
    post_height: float = 0.24
    arm_length: float = 0.15
    arm_droop: float = np.deg2rad(15)  # the arm's slope down from horizontal
    shade_top_radius: float = 0.026
    shade_bottom_radius: float = 0.055
    shade_height: float = 0.065
    bulb_radius: float = 0.022
    bulb_drop: float = 0.03  # how far the bulb hangs below the shade's rim, to be seen lit
    shade_tilt: float = np.deg2rad(35)  # the shade's mouth turned forwards from straight down
    # behind the post, opposite the arm, with room for the hand beside the post
    switch_x: float = -0.07
    switch_radius: float = 0.014
    housing: tuple[float, float, float] = (0.04, 0.04, 0.012)

    @property
    def foot_top(self) -> float:
        return self.foot[2] / 2

    def arm_direction(self) -> np.ndarray:
        return np.array([np.cos(self.arm_droop), 0.0, -np.sin(self.arm_droop)])


def lamp_urdf(body_rgba: Rgba, shade_rgba: Rgba, switch_rgba: Rgba = (0.9, 0.9, 0.88, 1.0),
              geometry: LampGeometry = LampGeometry()) -> str:
    g = geometry
    housing_top = g.foot_top + g.housing[2]
    base = Link("base", [
        Shape("box", g.foot, rgba=body_rgba),
        Shape("box", g.housing, xyz=(g.switch_x, 0.0, g.foot_top + g.housing[2] / 2), rgba=body_rgba),
    ], 2.0)
    # stand frame: the foot of the post; the arm leaves the top of the post along arm_direction
    arm = g.arm_direction()
    post_top = np.array([0.0, 0.0, g.post_height])
    arm_pitch = np.arctan2(arm[0], arm[2])  # turns the cylinder's z axis onto the arm
    stand = Link("stand", [
        Shape("cylinder", (g.post_radius, g.post_height), xyz=(0.0, 0.0, g.post_height / 2), rgba=body_rgba),
        Shape("sphere", (1.5 * g.post_radius,), xyz=tuple(post_top), rgba=body_rgba),
        Shape("cylinder", (0.8 * g.post_radius, g.arm_length), xyz=tuple(post_top + arm * g.arm_length / 2),
              rpy=(0.0, arm_pitch, 0.0), rgba=body_rgba),
    ], 0.5)
    # shade frame: the top of the shade, at the end of the arm, its axis down and tilted forwards
    flare = np.arctan2(g.shade_bottom_radius - g.shade_top_radius, g.shade_height)
    wall = 0.003
    mid_radius = (g.shade_top_radius + g.shade_bottom_radius) / 2 - wall / 2
    shade = Link("shade", [
        Shape("cylinder", (g.shade_top_radius, 0.006), xyz=(0.0, 0.0, -0.003), rgba=shade_rgba),
        *ring_shapes(mid_radius, wall, g.shade_height, -g.shade_height / 2, shade_rgba, segments=20, flare=flare),
    ], 0.1)
    bulb_z = -g.shade_height - g.bulb_drop + g.bulb_radius
    bulb = Link("bulb", [Shape("sphere", (g.bulb_radius,), rgba=BULB_OFF)], 0.02)
    switch = Link("switch", [Shape("cylinder", (g.switch_radius, 0.016), rgba=switch_rgba)], 0.02)
    joints = [
        Joint("post", "fixed", "base", "stand", xyz=(g.post_x, 0.0, g.foot_top)),
        Joint("arm_end", "fixed", "stand", "shade", xyz=tuple(post_top + arm * g.arm_length),
              rpy=(0.0, -g.shade_tilt, 0.0)),
        Joint("socket", "fixed", "shade", "bulb", xyz=(0.0, 0.0, bulb_z)),
        # the cap's centre 5 mm above the housing: it stands 13 mm proud and ends 1 mm proud when pressed
        Joint("press", "prismatic", "base", "switch", xyz=(g.switch_x, 0.0, housing_top + 0.005), axis=(0, 0, 1),
              lower=-BUTTON_TRAVEL, upper=0.0),
    ]
    return urdf_text("lamp", [base, stand, shade, bulb, switch], joints)
