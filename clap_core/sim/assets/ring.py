"""The circular wall hollow bodies are made of (cups, jars, bulb sockets, the lamp shade).

URDF has no tube primitive and a convex hull would fill the opening, so a wall is a ring of thin boxes:
PyBullet then collides with the true hollow, and fingers can close on the wall from both sides.
"""

from __future__ import annotations

import numpy as np

from .urdf import Rgba, Shape


def ring_shapes(inner_radius: float, thickness: float, height: float, z: float, rgba: Rgba,
                segments: int = 16, flare: float = 0.0) -> list[Shape]:
    """A circular wall between the planes `z -+ height / 2`, centred on the z axis, with `inner_radius` at
    mid-height. `flare` (rad) leans the wall outwards towards the bottom (a lamp shade), or towards the top
    when negative (a flared cup). Segments are as long as the widest outer chord, so that neighbours meet
    on the outside without gaps."""
    outer = inner_radius + thickness + height / 2 * abs(np.tan(flare))
    middle = inner_radius + thickness / 2
    chord = 2 * outer * np.tan(np.pi / segments)
    return [
        Shape("box", (thickness, chord, height / np.cos(flare)), xyz=(middle * np.cos(a), middle * np.sin(a), z),
              rpy=(0.0, -flare, a), rgba=rgba)
        for a in np.arange(segments) * (2 * np.pi / segments)
    ]
