"""Training-data speed: building robot-trajectory samples on the fly (episode decode, fuse, full and
zoomed views, augmentation) against reading their views from the on-disk view cache, the cache's size,
and DataLoader throughput with worker processes.

    python bench/bench_datasets.py [--image-size 256] [--resolution 224] [--samples 20]

Collects a small dataset into a temporary folder first (two variations, one episode each). Single-sample
timings use one torch thread, as a DataLoader worker does.
"""

from __future__ import annotations

import argparse
import shutil
import tempfile
import time
from pathlib import Path

import torch
from rich.console import Console
from rich.table import Table
from torch.utils.data import DataLoader

from clap_core.data.collect import CollectConfig, collect
from clap_core.data.dataset import Dataset
from clap_core.data.episode import read_episode, read_observation
from clap_core.data.trajectories import TrajectoryConfig, TrajectoryDataset, collate_trajectories
from clap_core.geometry import ViewGeometry


def per_sample(ds: TrajectoryDataset, samples: int) -> float:
    """Seconds per sample over the first `samples` indices (a warm-up sample past them first)."""
    n = min(samples, len(ds) - 1)
    ds[n]
    start = time.perf_counter()
    for i in range(n):
        ds[i]
    return (time.perf_counter() - start) / n


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--image-size", type=int, default=256)
    parser.add_argument("--resolution", type=int, default=224)
    parser.add_argument("--samples", type=int, default=20)
    parser.add_argument("--tasks", default="pick_and_lift+0,open_drawer+0")
    args = parser.parse_args()
    root = Path(tempfile.mkdtemp(prefix="clap-bench-data-"))
    try:
        list(collect(root, CollectConfig(tasks=tuple(args.tasks.split(",")), episodes_per_variation=1,
                                         image_size=args.image_size))[1])
        table = Table(title=f"trajectory samples: {args.image_size}px cameras -> 3 views at {args.resolution}px")
        table.add_column("measure")
        table.add_column("value", justify="right")
        torch.set_num_threads(1)
        row = Dataset(root).index()[0]
        start = time.perf_counter()
        episode = read_episode(root / row["file"])
        table.add_row(f"decode a whole episode ({len(episode.obs_action)} observations)",
                      f"{(time.perf_counter() - start) * 1e3:.0f} ms")
        start = time.perf_counter()
        read_observation(root / row["file"], len(episode.obs_action) // 2)
        table.add_row("decode one observation of it", f"{(time.perf_counter() - start) * 1e3:.0f} ms")
        geometry = ViewGeometry(resolution=args.resolution)
        cache = root / "cache"
        cached_config = TrajectoryConfig(geometry=geometry, draws_per_sample=4)
        for label, ds in (("on the fly, augmented", TrajectoryDataset(root, TrajectoryConfig(geometry=geometry))),
                          ("on the fly, no augmentation",
                           TrajectoryDataset(root, TrajectoryConfig(geometry=geometry, augment=None))),
                          ("first epoch with the view cache (build + write)",
                           TrajectoryDataset(root, cached_config, cache=cache)),
                          ("later epochs with the view cache (read)",
                           TrajectoryDataset(root, cached_config, cache=cache))):
            table.add_row(f"one sample, {label}", f"{per_sample(ds, args.samples) * 1e3:.1f} ms")
        entries = list(ds.cache.folder.glob("*.npz"))
        table.add_row("view cache entry (full + zoomed views, exact)",
                      f"{sum(e.stat().st_size for e in entries) / len(entries) / 1e6:.2f} MB")
        for i in range(len(ds)):  # every sample's first draw in the cache
            ds[i]
        torch.set_num_threads(2)
        for label, ds in (("on the fly", TrajectoryDataset(root, TrajectoryConfig(geometry=geometry))),
                          ("from the view cache", TrajectoryDataset(root, cached_config, cache=cache))):
            for workers in (0, 2):
                loader = DataLoader(ds, batch_size=8, shuffle=True, num_workers=workers,
                                    collate_fn=collate_trajectories)
                start = time.perf_counter()
                count = sum(len(batch["step"]) for batch in loader)
                table.add_row(f"DataLoader {label}, {workers} workers, batch 8",
                              f"{count / (time.perf_counter() - start):.1f} samples/s")
        Console(width=110).print(table)
    finally:
        shutil.rmtree(root)


if __name__ == "__main__":
    main()
