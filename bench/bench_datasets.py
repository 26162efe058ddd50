"""Training-data speed: building robot-trajectory samples on the fly (episode decode, fuse, full and
zoomed views, augmentation), and DataLoader throughput with worker processes.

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
        for label, config in (("augmented", TrajectoryConfig(geometry=geometry)),
                              ("no augmentation", TrajectoryConfig(geometry=geometry, augment=None))):
            ds = TrajectoryDataset(root, config)
            ds[0]  # warm-up
            n = min(args.samples, len(ds))
            start = time.perf_counter()
            for i in range(n):
                ds[i]
            table.add_row(f"build one sample, {label}", f"{(time.perf_counter() - start) / n * 1e3:.1f} ms")
        ds = TrajectoryDataset(root, TrajectoryConfig(geometry=geometry))
        torch.set_num_threads(2)
        for workers in (0, 2):
            loader = DataLoader(ds, batch_size=8, shuffle=True, num_workers=workers, collate_fn=collate_trajectories)
            start = time.perf_counter()
            count = sum(len(batch["step"]) for batch in loader)
            table.add_row(f"DataLoader, {workers} workers, batch 8", f"{count / (time.perf_counter() - start):.1f} samples/s")
        Console(width=110).print(table)
    finally:
        shutil.rmtree(root)


if __name__ == "__main__":
    main()
