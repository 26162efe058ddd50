"""Groceries and a stack of money, generated as coloured boxes and cylinders with item-specific sizes.

Sizes are those of the YCB items RLBench uses, scaled where needed so that every item is graspable from
above (one side under 7 cm: the Panda's fingers open to 8 cm). Every body's origin is the centre of its
bounding box, so that an item stands on the table when loaded half its height above it.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .urdf import Link, Rgba, Shape, urdf_text


@dataclass(frozen=True)
class Grocery:
    """`kind`: box (`size` = full extents x, y, z, x the thin side), can or bottle (`size` = radius, height).
    The label is a visual band around the middle; a bottle is a body and a narrower cap."""

    name: str
    kind: str
    size: tuple[float, ...]
    rgba: Rgba
    label_rgba: Rgba
    mass: float = 0.15

    @property
    def half_extents(self) -> np.ndarray:
        if self.kind == "box":
            return np.asarray(self.size) / 2
        radius, height = self.size
        return np.array([radius, radius, height / 2])

    @property
    def footprint_radius(self) -> float:
        return float(np.hypot(*self.half_extents[:2])) if self.kind == "box" else float(self.size[0])

    def shapes(self) -> list[Shape]:
        if self.kind == "box":
            x, y, z = self.size
            return [Shape("box", (x, y, z), rgba=self.rgba),
                    Shape("box", (x + 0.002, y + 0.002, 0.4 * z), rgba=self.label_rgba, collide=False)]
        radius, height = self.size
        if self.kind == "can":
            return [Shape("cylinder", (radius, height), rgba=self.rgba),
                    Shape("cylinder", (radius + 0.001, 0.5 * height), xyz=(0, 0, -0.2 * height), rgba=self.label_rgba,
                          collide=False)]
        if self.kind == "bottle":
            body, cap = 0.8 * height, 0.2 * height
            return [Shape("cylinder", (radius, body), xyz=(0, 0, (body - height) / 2), rgba=self.rgba),
                    Shape("cylinder", (0.4 * radius, cap), xyz=(0, 0, (height - cap) / 2), rgba=self.label_rgba)]
        raise ValueError(f"unknown grocery kind {self.kind!r}")

    def urdf(self) -> str:
        return urdf_text(self.name.replace(" ", "_"), [Link("base", self.shapes(), self.mass)])


# GemBench's put_groceries_in_cupboard items, in the order of its variation indices.
GROCERIES = {g.name: g for g in (
    Grocery("crackers box", "box", (0.045, 0.11, 0.14), (0.8, 0.12, 0.08, 1), (0.95, 0.85, 0.3, 1), 0.2),
    Grocery("chocolate jello box", "box", (0.035, 0.085, 0.07), (0.35, 0.2, 0.1, 1), (0.9, 0.9, 0.85, 1)),
    Grocery("strawberry jello box", "box", (0.035, 0.085, 0.07), (0.9, 0.3, 0.4, 1), (0.9, 0.9, 0.85, 1)),
    Grocery("soup can", "can", (0.033, 0.10), (0.8, 0.1, 0.1, 1), (0.95, 0.95, 0.95, 1)),
    Grocery("tuna can", "can", (0.032, 0.035), (0.75, 0.75, 0.78, 1), (0.15, 0.3, 0.7, 1), 0.1),
    Grocery("spam can", "box", (0.05, 0.09, 0.055), (0.15, 0.25, 0.6, 1), (0.95, 0.8, 0.1, 1)),
    Grocery("coffee can", "can", (0.032, 0.12), (0.2, 0.15, 0.12, 1), (0.85, 0.1, 0.1, 1)),
    Grocery("mustard bottle", "bottle", (0.028, 0.16), (0.95, 0.8, 0.05, 1), (0.9, 0.2, 0.1, 1)),
    Grocery("sugar box", "box", (0.04, 0.09, 0.17), (0.95, 0.95, 0.9, 1), (0.95, 0.75, 0.1, 1)),
)}

MONEY_SIZE = (0.10, 0.05, 0.02)  # a stack of banknotes lying flat


def money_urdf(size=MONEY_SIZE) -> str:
    """Green notes held by a white paper band across the middle."""
    x, y, z = size
    return urdf_text("money", [Link("base", [
        Shape("box", tuple(size), rgba=(0.45, 0.65, 0.4, 1.0)),
        Shape("box", (0.25 * x, y + 0.002, z + 0.002), rgba=(0.95, 0.95, 0.9, 1.0), collide=False),
    ], 0.05)])
