"""Seeded, collision-free placement of objects on the table."""

from __future__ import annotations

import numpy as np

from ..errors import SceneError
from ..sim.world import TABLE_HEIGHT

# Where objects may stand: reachable by the Panda from above and seen by the cameras.
WORKSPACE = ((0.05, -0.30), (0.50, 0.30))


def sample_positions(rng: np.random.Generator, radii, region=WORKSPACE, taken=(), margin: float = 0.02,
                     max_tries: int = 2000, restarts: int = 50) -> list[np.ndarray]:
    """Table positions (x, y, table height) for discs of the given radii, none overlapping each other or
    the `taken` discs ((x, y, r) triples).

    Discs are placed one after another; when the first ones leave no room for the next (a crowded region),
    the whole arrangement is drawn again, up to `restarts` times. A scene placed at the first attempt
    consumes the generator exactly as before restarts existed, so its seed gives the same scene."""
    for _ in range(restarts):
        positions = _arrange(rng, radii, region, taken, margin, max_tries)
        if positions is not None:
            return positions
    raise SceneError(f"could not place {len(radii)} objects in {region} in {restarts} attempts")


def _arrange(rng: np.random.Generator, radii, region, taken, margin: float, max_tries: int) -> list[np.ndarray] | None:
    """One attempt: each disc at the first of `max_tries` uniform draws clear of the others; None as soon
    as a disc finds no room."""
    (x0, y0), (x1, y1) = region
    placed, out = [tuple(t) for t in taken], []
    for r in radii:
        for _ in range(max_tries):
            x, y = rng.uniform(x0 + r, x1 - r), rng.uniform(y0 + r, y1 - r)
            if all(np.hypot(x - px, y - py) >= r + pr + margin for px, py, pr in placed):
                placed.append((x, y, r))
                out.append(np.array([x, y, TABLE_HEIGHT]))
                break
        else:
            return None
    return out
