"""Where a training step's time goes, for the planner, the actor and RVT-2 at their cpu presets
(examples/configs/*-cpu.yaml): per optimiser step, the batch's production - reading the observation, fusing
its cloud, rendering the views (or reading them from the view cache), the rest of building the samples,
collating them (for the planner, the processor's tokenising and image patching) -, the forward pass
(`job.loss`), the backward pass and the optimiser (clipping, the step, zeroing); samples/s of the whole step.

    python bench/training_step_split.py [--threads 1 2] [--steps 20] [--image-size 128]
        [--out bench/results/training_step_split.txt]

A small dataset is collected first into a temporary folder (push_button+0 and open_drawer+0, 2 episodes
each, 3 object scenes each and 2 of the object library). The steps follow the training loop's order (its
seeded `EpochBatches`, epoch after epoch), after 2 untimed steps; "view cache" rows first pass once over the
same batches to fill the cache, then time reading it. Each (job, threads, data) runs in its own process, its
math libraries pinned to the thread count before torch is imported (bench/threads.py).
"""

from __future__ import annotations

import argparse
import json
import os
import shlex
import subprocess
import sys
import tempfile
import time
from collections import defaultdict
from pathlib import Path

from threads import pin_threads

JOBS = ("planner", "actor", "rvt2")
DATA = ("on the fly", "view cache")
# batch production's parts, as the instrumented functions report them; "sample, rest" is what is left of
# building the samples (augmentation, targets, prompts), "collate" the job's collate
READ, FUSE, RENDER, CACHE_READ = "read obs", "fuse", "render", "cache read"
PHASES = (READ, FUSE, RENDER, CACHE_READ, "sample, rest", "collate", "forward", "backward", "optimiser")


def _args():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--threads", type=int, nargs="+", default=[1, 2])
    parser.add_argument("--steps", type=int, default=20, help="timed optimiser steps per measurement")
    parser.add_argument("--image-size", type=int, default=128, help="camera resolution of the dataset")
    parser.add_argument("--jobs", nargs="+", choices=JOBS, default=list(JOBS))
    parser.add_argument("--out", type=Path, default=Path("bench/results/training_step_split.txt"))
    parser.add_argument("--one", nargs=3, metavar=("JOB", "DATA", "THREADS"), help=argparse.SUPPRESS)
    parser.add_argument("--data", type=Path, help=argparse.SUPPRESS)
    return parser.parse_args()


ARGS = _args()
if ARGS.one:
    pin_threads(int(ARGS.one[2]))

import contextlib  # noqa: E402
import dataclasses  # noqa: E402

import torch  # noqa: E402
from rich.console import Console  # noqa: E402
from rich.table import Table  # noqa: E402

from clap_core.data import object_positions, trajectories  # noqa: E402
from clap_core.data.collect import CollectConfig, collect  # noqa: E402
from clap_core.data.view_cache import ViewCache  # noqa: E402
from clap_core.geometry import CropZoom  # noqa: E402
from clap_core.training.loop import EpochBatches, make_optimizer  # noqa: E402
from bench_sim import stopwatch  # noqa: E402

SPENT: dict[str, float] = defaultdict(float)


# the batch production's parts, timed for the whole of this process (a measurement runs in a child of its own)
INSTRUMENTS = contextlib.ExitStack()


def instrument(owner, name: str, label: str) -> None:
    INSTRUMENTS.enter_context(stopwatch(owner, name, SPENT, label))


for module, reader in ((trajectories, "read_observation"), (object_positions, "read_object_scene")):
    instrument(module, reader, READ)
    instrument(module, "fuse", FUSE)
    instrument(module, "render_views", RENDER)
instrument(CropZoom, "render", RENDER)  # the zoomed views (it calls geometry.views.render_views, not wrapped)
instrument(ViewCache, "load", CACHE_READ)
instrument(ViewCache, "store", "cache write")  # only while the cache fills, before the timed steps


def build(name: str, data: Path, cached: bool, cache_dir: Path):
    """The job of the cpu preset on all of `data` (nothing held out) and its optimiser settings."""
    if name == "planner":
        from clap_core.planner import build_job, resolve_planner_config

        config = dataclasses.replace(resolve_planner_config("cpu"), val_fraction=0, view_cache=cached)
        return build_job(data, config), config.optim
    from clap_core.actor.training import build_job, resolve_actor_config

    config = resolve_actor_config("cpu", baseline="rvt2" if name == "rvt2" else None)
    # a cache needs a fixed pool of draws: one, so that every epoch reads it
    config = dataclasses.replace(config, val_fraction=0, cache=str(cache_dir) if cached else None,
                                 draws_per_sample=1 if cached else None)
    return build_job(data, config), config.optim


def batch_order(size: int, optim, count: int) -> list[tuple[int, list[int]]]:
    """(epoch, indices) of the first `count` micro-batches the training loop draws."""
    order, epoch = [], 0
    while len(order) < count:
        order += [(epoch, b) for b in EpochBatches(size, optim.batch_size, optim.seed, epoch)]
        epoch += 1
    return order[:count]


def measure(name: str, data_mode: str, threads: int, data: Path, steps: int, warmup: int = 2) -> dict:
    torch.set_num_threads(threads)
    with tempfile.TemporaryDirectory() as cache_dir:
        job, optim = build(name, data, data_mode == "view cache", Path(cache_dir))
        dataset = job.train_dataset()
        torch.manual_seed(optim.seed)
        model = job.build_model()
        model.train()
        params = job.trainable_parameters(model)
        optimizer = make_optimizer(params, optim)
        order = batch_order(len(dataset), optim, warmup + steps)
        if data_mode == "view cache":  # the first pass renders and stores; the timed one reads
            for epoch, indices in order:
                dataset.set_epoch(epoch)
                for i in indices:
                    dataset[i]
        load = [os.getloadavg()[0]]
        totals: dict[str, float] = defaultdict(float)
        samples = 0
        for s, (epoch, indices) in enumerate(order):
            if s == warmup:
                SPENT.clear()
                totals.clear()
                samples, start = 0, time.perf_counter()
            dataset.set_epoch(epoch)
            t0 = time.perf_counter()
            items = [dataset[i] for i in indices]
            t1 = time.perf_counter()
            batch = job.collate(items)
            t2 = time.perf_counter()
            loss, _ = job.loss(model, batch)
            t3 = time.perf_counter()
            loss.backward()
            loss.item()
            t4 = time.perf_counter()
            if optim.clip_grad is not None:
                torch.nn.utils.clip_grad_norm_(params, optim.clip_grad)
            optimizer.step()
            optimizer.zero_grad(set_to_none=True)
            t5 = time.perf_counter()
            for phase, seconds in (("samples", t1 - t0), ("collate", t2 - t1), ("forward", t3 - t2),
                                   ("backward", t4 - t3), ("optimiser", t5 - t4)):
                totals[phase] += seconds
            samples += len(indices)
        wall = time.perf_counter() - start
    load.append(os.getloadavg()[0])
    parts = {label: SPENT.get(label, 0.0) for label in (READ, FUSE, RENDER, CACHE_READ)}
    totals["sample, rest"] = totals.pop("samples") - sum(parts.values())
    ms = {phase: 1e3 * (parts | totals)[phase] / steps for phase in PHASES}
    return {"ms": ms, "step_ms": 1e3 * wall / steps, "samples_per_s": samples / wall,
            "batch": optim.batch_size, "samples": len(dataset), "load": load,
            "mixture": dataset.counts() if hasattr(dataset, "counts") else None}


def collect_data(root: Path, image_size: int) -> Path:
    tasks = ("push_button+0", "open_drawer+0")
    for config in (CollectConfig(tasks=tasks, episodes_per_variation=2, image_size=image_size),
                   CollectConfig(tasks=tasks, object_scenes=3, image_size=image_size),
                   CollectConfig(library_scenes=2, image_size=image_size)):
        list(collect(root, config)[1])
    return root


def table(results: list[tuple[str, str, int, dict]], title: str) -> Table:
    out = Table(title=title)
    for column in ("job", "data", "thr", *PHASES, "step ms", "samples/s", "load"):
        out.add_column(column, justify="left" if column in ("job", "data") else "right")
    for name, data_mode, threads, m in results:
        step = sum(m["ms"].values())
        cells = [f"{ms:.0f} ({100 * ms / step:.0f}%)" if ms >= 0.5 else "-" for ms in m["ms"].values()]
        out.add_row(name, data_mode, str(threads), *cells, f"{m['step_ms']:.0f}", f"{m['samples_per_s']:.1f}",
                    "-".join(f"{x:.1f}" for x in m["load"]))
    return out


def main() -> None:
    if ARGS.one:
        name, data_mode, threads = ARGS.one
        print(json.dumps(measure(name, data_mode, int(threads), ARGS.data, ARGS.steps)))
        return
    command = shlex.join(["python", *sys.argv])
    with tempfile.TemporaryDirectory(prefix="clap-bench-split-") as tmp:
        data = collect_data(Path(tmp) / "data", ARGS.image_size)
        results = []
        for threads in ARGS.threads:
            for name in ARGS.jobs:
                for data_mode in DATA:
                    out = subprocess.run([sys.executable, __file__, "--one", name, data_mode, str(threads),
                                          "--data", str(data), "--steps", str(ARGS.steps)],
                                         capture_output=True, text=True)
                    if out.returncode:
                        sys.exit(f"{name}, {data_mode}, {threads} thread(s) failed:\n{out.stderr[-3000:]}")
                    results.append((name, data_mode, threads, json.loads(out.stdout.strip().splitlines()[-1])))
                    print(name, data_mode, threads, f"{results[-1][3]['samples_per_s']:.1f} samples/s", flush=True)
    console = Console(record=True, width=200)
    console.print(command)
    console.print(table(results, f"training step split: ms per optimiser step (share of the step), cpu presets, "
                                 f"{ARGS.image_size} px cameras, {ARGS.steps} steps after 2 untimed"))
    sizes = {name: m for name, _, _, m in results}
    console.print("batch size and samples in one epoch: " + ", ".join(
        f"{name} {m['batch']} of {m['samples']}" for name, m in sizes.items()))
    if "planner" in sizes:
        console.print(f"planner epoch mixture: {sizes['planner']['mixture']} (a planner step's data share follows it: "
                      "a dataset of the recipe's size has more view samples per language plan)")
    cores = os.cpu_count()
    console.print(f"load: the 1-min load average at the start and end of each measurement, on {cores} cores")
    if max(x for *_, m in results for x in m["load"]) >= cores:
        console.print("The cores were oversubscribed by other work (load average at or above the cores): every figure "
                      "is on loaded cores, and a row with more threads measures contention, not what a second thread "
                      "gains.")
    ARGS.out.parent.mkdir(parents=True, exist_ok=True)
    ARGS.out.write_text(console.export_text())


if __name__ == "__main__":
    main()
