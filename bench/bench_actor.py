"""The actor's and the RVT-2 baseline's cost: parameters, forward and training-step time per sample, peak
memory, for the cpu presets (tiny models) and the paper presets (the real architectures, built from their
published configurations - SigLIP base patch16-224: hidden 768, 12 layers, patch 16; DINOv2 base: hidden
768, 12 layers, patch 14; CLIP ViT-B/32's text model: width 512, 12 layers - with random weights, since none
can be downloaded here); then what a cpu-preset run gets through in an hour: samples/s of the whole
training step with samples built on the fly and read from the view cache.

    python bench/bench_actor.py [--threads 1] [--image-size 128] [--out bench/results/actor.txt]

Each model is measured in its own process, so that its peak resident memory is its own. One torch thread
by default: the cpu recipe trains the actor on one core while the planner takes the other.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import os
import resource
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import torch
from rich.console import Console
from rich.table import Table

from clap_core.actor.encoders import byte_tokenizer
from clap_core.actor.model import RVT2, Actor
from clap_core.actor.training import ActorJob, resolve_actor_config
from clap_core.data.collect import CollectConfig, collect

MODELS = {  # name: (preset, baseline, batch for the timings)
    "actor cpu (tiny)": ("cpu", None, 16),
    "rvt2 cpu (tiny)": ("cpu", "rvt2", 16),
    "actor paper (SigLIP-B/16 + DINOv2-B, frozen)": ("paper", None, 4),
    "rvt2 paper": ("paper", "rvt2", 4),
}


def paper_sources(folder: Path) -> dict[str, Path]:
    """The paper's encoders as configuration folders (architecture only: the weights stay random)."""
    from transformers import CLIPTextConfig, Dinov2Config, SiglipConfig

    configs = {"siglip": SiglipConfig(), "dinov2": Dinov2Config(image_size=518), "clip": CLIPTextConfig()}
    for name, config in configs.items():  # the transformers defaults are these base models' numbers
        config.save_pretrained(folder / name)
        byte_tokenizer(77).save_pretrained(folder / name)
    return {name: folder / name for name in configs}


def measure(name: str, data: Path, threads: int) -> dict:
    torch.set_num_threads(threads)
    preset, baseline, batch_size = MODELS[name]
    config = resolve_actor_config(preset, baseline=baseline)
    config = dataclasses.replace(config, val_fraction=0)
    job = ActorJob(config, data)
    model_class = RVT2 if baseline else Actor
    with tempfile.TemporaryDirectory() as folder:
        model = model_class(config, sources=paper_sources(Path(folder)) if preset == "paper" else None, weights=False)
    dataset = job.train_dataset()
    batch = job.collate([dataset[i % len(dataset)] for i in range(batch_size)])
    params = sum(p.numel() for p in model.parameters())
    trainable = sum(p.numel() for p in job.trainable_parameters(model))
    model.eval()
    with torch.no_grad():
        model(batch)
        start = time.perf_counter()
        model(batch)
        forward = (time.perf_counter() - start) / batch_size
    model.train()
    optimizer = torch.optim.AdamW(job.trainable_parameters(model), lr=1e-4)
    times = []
    for _ in range(2):  # the first step allocates the optimiser state
        start = time.perf_counter()
        loss, _ = job.loss(model, batch)
        loss.backward()
        optimizer.step()
        optimizer.zero_grad(set_to_none=True)
        times.append((time.perf_counter() - start) / batch_size)
    return {"params": params, "trainable": trainable, "batch": batch_size, "forward_ms": forward * 1e3,
            "train_ms": times[-1] * 1e3, "peak_mb": resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024,
            "views": f"{config.view_size} px, {config.grid}x{config.grid} tokens"}


def throughput(preset: str, baseline: str | None, data: Path, cache: Path | None, steps: int) -> float:
    """Samples/s of the whole training step (sample building or cache read, forward, backward, optimiser)
    at the preset's batch size, after one warm-up step; with a cache, a second pass reads it."""
    config = resolve_actor_config(preset, baseline=baseline)
    config = dataclasses.replace(config, val_fraction=0, cache=str(cache) if cache else None,
                                 draws_per_sample=1 if cache else None)
    job = ActorJob(config, data)
    dataset, model = job.train_dataset(), job.build_model()
    optimizer = torch.optim.AdamW(job.trainable_parameters(model), lr=1e-4)
    b = config.optim.batch_size
    indices = [[(s * b + i) % len(dataset) for i in range(b)] for s in range(steps + 1)]
    if cache is not None:
        for i in range(len(dataset)):
            dataset[i]  # fill the cache: later epochs read it

    def step(batch_indices):
        loss, _ = job.loss(model, job.collate([dataset[i] for i in batch_indices]))
        loss.backward()
        optimizer.step()
        optimizer.zero_grad(set_to_none=True)

    step(indices[0])
    start = time.perf_counter()
    for batch_indices in indices[1:]:
        step(batch_indices)
    return steps * b / (time.perf_counter() - start)


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--threads", type=int, default=1)
    parser.add_argument("--image-size", type=int, default=128, help="camera resolution of the dataset")
    parser.add_argument("--steps", type=int, default=6, help="training steps per throughput measurement")
    parser.add_argument("--out", type=Path, default=Path("bench/results/actor.txt"))
    parser.add_argument("--one", help=argparse.SUPPRESS)
    parser.add_argument("--data", type=Path, help=argparse.SUPPRESS)
    args = parser.parse_args()
    if args.one:  # a child process: one model
        print(json.dumps(measure(args.one, args.data, args.threads)))
        return
    root = Path(tempfile.mkdtemp(prefix="clap-bench-actor-"))
    try:
        list(collect(root / "data", CollectConfig(tasks=("push_button+0", "open_drawer+0"), episodes_per_variation=1,
                                                  image_size=args.image_size))[1])
        console = Console(record=True, width=130)
        table = Table(title=f"actor models, {args.threads} torch thread(s), {args.image_size} px cameras, CPU")
        for column in ("model", "views", "params", "trainable", "batch", "forward ms/sample", "train step ms/sample",
                       "peak RSS MB"):
            table.add_column(column, justify="left" if column in ("model", "views") else "right")
        for name in MODELS:
            out = subprocess.run([sys.executable, __file__, "--one", name, "--data", str(root / "data"),
                                  "--threads", str(args.threads)], capture_output=True, text=True, check=True)
            m = json.loads(out.stdout.strip().splitlines()[-1])
            table.add_row(name, m["views"], f"{m['params'] / 1e6:.1f} M", f"{m['trainable'] / 1e6:.1f} M", str(m["batch"]),
                          f"{m['forward_ms']:.0f}", f"{m['train_ms']:.0f}", f"{m['peak_mb']:.0f}")
        console.print(table)
        torch.set_num_threads(args.threads)
        runs = Table(title="cpu presets: whole training steps (data + forward + backward + optimiser)")
        for column in ("preset", "samples", "samples/s", "steps of 16 per hour"):
            runs.add_column(column, justify="left" if column in ("preset", "samples") else "right")
        for label, baseline in (("actor-cpu", None), ("rvt2-cpu", "rvt2")):
            for cache in (None, root / f"cache-{label}"):
                rate = throughput("cpu", baseline, root / "data", cache, args.steps)
                runs.add_row(label, "view cache (read)" if cache else "built on the fly", f"{rate:.1f}",
                             f"{rate * 3600 / 16:.0f}")
        console.print(runs)
        console.print(f"load average (1 min) when the measurements ended: {os.getloadavg()[0]:.1f} on "
                      f"{os.cpu_count()} cores (other work on the machine slows every number above)")
        args.out.parent.mkdir(parents=True, exist_ok=True)
        args.out.write_text(console.export_text())
    finally:
        shutil.rmtree(root, ignore_errors=True)


if __name__ == "__main__":
    main()
