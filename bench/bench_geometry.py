"""Geometry speed: fuse + project one observation (4 cameras at 256x256 into 3 views at 224x224) and lift
three 224x224 heatmaps to 3D, each next to a straightforward reference in the same run.

    python bench/bench_geometry.py [--threads 1] [--batch 8] [--repeat 20]

One thread by default: dataset building runs in DataLoader workers, which PyTorch gives one thread each.
Both sides run on the same number of threads, the numpy reference's BLAS included (its thread pools are
sized from the environment when numpy is first imported, so the variables are set before that), and the
speed-ups compare wall times. CPU time is shown too: on a machine busy with other work, wall time
includes waiting for a core.
"""

from __future__ import annotations

import argparse
import os
import statistics
import sys
import time

from threads import pin_threads


def _threads_from_argv() -> int:
    parser = argparse.ArgumentParser(add_help=False)
    parser.add_argument("--threads", type=int, default=1, help="torch and BLAS threads, both sides")
    return parser.parse_known_args(sys.argv[1:])[0].threads


pin_threads(_threads_from_argv())

import numpy as np  # noqa: E402
import torch  # noqa: E402
from rich.console import Console  # noqa: E402
from rich.table import Table  # noqa: E402

from clap_core.geometry import (ViewGeometry, fuse, lift_heatmaps, lift_heatmaps_reference,  # noqa: E402
                                render_views, render_views_reference, stack_frames)
from clap_core.sim.cameras import CameraConfig, fused_point_cloud  # noqa: E402
from clap_core.sim.world import SCENE_BOUNDS  # noqa: E402
from clap_core.tasks.env import EnvConfig, TaskEnv  # noqa: E402


def median_seconds(fn, repeat: int) -> tuple[float, float]:
    """Median wall time and median CPU time of this process per call. On a machine shared with other
    work, CPU time is what the call would take on an idle core (one thread)."""
    fn()  # warm-up
    wall, cpu = [], []
    for _ in range(repeat):
        start, start_cpu = time.perf_counter(), time.process_time()
        fn()
        wall.append(time.perf_counter() - start)
        cpu.append(time.process_time() - start_cpu)
    return statistics.median(wall), statistics.median(cpu)


def reference_fuse_and_project(frames, geometry: ViewGeometry):
    points, colors = fused_point_cloud(frames)
    inside = np.all((points >= SCENE_BOUNDS[0]) & (points <= SCENE_BOUNDS[1]), axis=1)
    return render_views_reference(points[inside], colors[inside], geometry)


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--threads", type=int, default=1, help="torch and BLAS threads, both sides")
    parser.add_argument("--batch", type=int, default=8, help="observations per batched call")
    parser.add_argument("--repeat", type=int, default=20)
    parser.add_argument("--task", default="pick_and_lift+0")
    args = parser.parse_args()
    torch.set_num_threads(args.threads)
    geometry = ViewGeometry()

    env = TaskEnv(args.task, EnvConfig(cameras=CameraConfig(256)))
    env.reset(0)
    frames = env.cameras.render_all()
    env.close()
    arrays = stack_frames(frames)
    batch = {k: np.stack([v] * args.batch) for k, v in arrays.items()}
    kept = int((~torch.isnan(fuse(**arrays).points[:, 0])).sum())

    def fuse_and_project(observations):
        cloud = fuse(**observations, bounds=None)  # the renderer crops to its box
        return render_views(cloud.points, cloud.colors, geometry)

    heatmaps = torch.randn(3, 224, 224, generator=torch.Generator().manual_seed(0))
    heatmap_batch = torch.randn(args.batch, 3, 224, 224, generator=torch.Generator().manual_seed(1))
    assert torch.equal(lift_heatmaps(heatmaps, geometry)[0], lift_heatmaps_reference(heatmaps, geometry)[0])

    def per_item(timing: tuple[float, float], n: int) -> tuple[float, float]:
        return timing[0] / n, timing[1] / n

    rows = [
        ("fuse + project, 1 observation", median_seconds(lambda: fuse_and_project(arrays), args.repeat),
         median_seconds(lambda: reference_fuse_and_project(frames, geometry), max(3, args.repeat // 5)),
         "numpy unproject + per-view sort + splat loop"),
        (f"fuse + project, batch of {args.batch}, per observation",
         per_item(median_seconds(lambda: fuse_and_project(batch), max(3, args.repeat // 4)), args.batch), None, ""),
        ("lift heatmaps, 1 x 3 views", median_seconds(lambda: lift_heatmaps(heatmaps, geometry), args.repeat),
         median_seconds(lambda: lift_heatmaps_reference(heatmaps, geometry), 3), "brute force over 224^3 cells"),
        (f"lift heatmaps, batch of {args.batch}, per sample",
         per_item(median_seconds(lambda: lift_heatmaps(heatmap_batch, geometry), max(3, args.repeat // 4)),
                  args.batch), None, ""),
    ]
    table = Table(title=f"clap geometry, {torch.get_num_threads()} torch and {args.threads} BLAS thread(s) on both "
                        f"sides, {os.cpu_count()} cores, "
                        f"load average {os.getloadavg()[0]:.1f}; {kept} of {4 * 256 * 256} points in the scene cube")
    for column in ("measure", "clap wall", "clap cpu", "reference wall", "reference cpu", "speed-up (wall)",
                   "reference is"):
        table.add_column(column, justify="left" if column in ("measure", "reference is") else "right")
    for name, (wall, cpu), reference, what in rows:
        cells = [f"{wall * 1e3:.1f} ms", f"{cpu * 1e3:.1f} ms"]
        if reference:
            cells += [f"{reference[0] * 1e3:.0f} ms", f"{reference[1] * 1e3:.0f} ms", f"{reference[0] / wall:.0f}x"]
        else:
            cells += ["", "", ""]
        table.add_row(name, *cells, what)
    Console(width=160).print(table)


if __name__ == "__main__":
    main()
