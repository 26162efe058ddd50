"""Held-out episodes for validation when no separate validation folder exists: whole records (never
observations of one episode on both sides) chosen by a seed, spread evenly over the variations."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from .dataset import Dataset


def split_episode_files(root: Path | str, val_fraction: float, seed: int,
                        kind: str = "episodes") -> tuple[list[str], list[str]]:
    """(train files, validation files) of a dataset's records of `kind` (episodes | object_scenes), as
    their paths in the index. Each variation's records are shuffled by the seed and the variations taken
    in turn, so the held-out `round(val_fraction * N)` records (at least one when val_fraction > 0, at
    most N - 1) cover as many variations as they can. Index order is kept within each side."""
    if not 0 <= val_fraction < 1:
        raise ValueError(f"val_fraction is in [0, 1), got {val_fraction}")
    rows = Dataset(root).index(kind)
    files = [row["file"] for row in rows]
    by_variation: dict[str, list[str]] = {}
    for row in rows:
        by_variation.setdefault(row["id"], []).append(row["file"])
    rng = np.random.default_rng(seed)
    queues = [list(rng.permutation(by_variation[v])) for v in sorted(by_variation)]
    order = [q[i] for i in range(max(map(len, queues), default=0)) for q in queues if i < len(q)]
    n_val = 0 if val_fraction == 0 or len(files) < 2 else min(len(files) - 1, max(1, round(val_fraction * len(files))))
    held_out = set(order[:n_val])
    return [f for f in files if f not in held_out], [f for f in files if f in held_out]
