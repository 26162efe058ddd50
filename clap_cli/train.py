"""`clap finetune-planner` and `clap train-actor`: options -> a job config (preset, --config, flags), then the
shared training loop under a progress line (clap_cli.progress). The work happens in clap_core.planner / clap_core.actor."""

from __future__ import annotations

from pathlib import Path
from typing import Optional

import typer
from rich.console import Console
from rich.markup import escape

from clap_cli.progress import ProgressLine

console = Console()

DATA_ARG = typer.Argument(..., help="dataset folder written by `clap collect`")
VAL_DATA = typer.Option(None, "--val-data", help="held-out dataset folder (e.g. collected with --seed 100, GemBench's "
                                                  "validation seed); default: whole episodes held out from DATA_DIR")
PRESET = typer.Option("cpu", help="cpu (tiny models, 2 CPU cores) | paper (the paper's models and hyper-parameters)")
CONFIG = typer.Option(None, help="YAML file of config fields over the preset; flags override it")
STEPS = typer.Option(None, help="optimiser steps (replaces the preset's epochs)")
EPOCHS = typer.Option(None, help="passes over the training data")
BATCH = typer.Option(None, "--batch-size", help="samples per step and device (before gradient accumulation)")
LR = typer.Option(None, help="peak learning rate")
VAL_EVERY = typer.Option(None, help="validate every N optimiser steps (0: at the end only)")
RESUME = typer.Option(False, "--resume", help="continue the run in --out from its last checkpoint")
SEED = typer.Option(None, min=0, help="the run's seed: initial weights and batch order (default 0); same seed, same run")
DEVICE = typer.Option(None, help="auto | cpu | cuda")
LOG_WITH = typer.Option(None, help="also log every metrics line to tensorboard | wandb | trackio | mlflow "
                                   "(through accelerate; RUN/metrics.jsonl stays the record)")


def check_arguments(data_dir: Path, val_data: Path | None, out: Path, resume: bool, log_with: str | None) -> None:
    """The checks that need no model library, made first: a usage error then appears at once, not after the
    5-20 s that torch and transformers take to import (the job's own checks repeat them)."""
    from clap_core.data.dataset import Dataset
    from clap_core.training import run_dir, trackers

    for folder in (data_dir, val_data):
        if folder is not None:
            Dataset.open(folder)
    run_dir.check_can_start(out, resume)
    trackers.check_log_with(log_with)


def run_training(job, out: Path, optim, resume: bool, title: str, log_with: str | None = None) -> None:
    from clap_core.training import train

    with ProgressLine(console, title) as line:
        def update(event: dict) -> None:
            line.update(event["step"], event["total"], f"loss {event['loss']:.4f} {event['samples_per_s']:.1f} samples/s")

        final = train(job, out, optim, resume=resume, progress=update, log_with=log_with)
    shown = ", ".join(f"{k.removeprefix('val/')} {v:.4g}" for k, v in final.items() if k.startswith("val/"))
    console.print(escape(f"{out}: model in {out / 'model'}, curves {out / 'curves.png'}, metrics {out / 'metrics.jsonl'}"),
                  soft_wrap=True)
    if shown:
        console.print(f"validation: {shown}")


def finetune_planner(
    data_dir: Path = DATA_ARG,
    out: Path = typer.Option(Path("runs/planner"), help="run folder (config, model, metrics, curves)"),
    val_data: Optional[Path] = VAL_DATA,
    preset: str = PRESET,
    config: Optional[Path] = CONFIG,
    model: Optional[str] = typer.Option(None, help="tiny | a Hugging Face id (Qwen/Qwen2.5-VL-3B-Instruct) | a local folder"),
    steps: Optional[int] = STEPS,
    epochs: Optional[float] = EPOCHS,
    batch_size: Optional[int] = BATCH,
    grad_accum: Optional[int] = typer.Option(None, help="micro-batches per optimiser step"),
    lr: Optional[float] = LR,
    lora_rank: Optional[int] = typer.Option(None, help="LoRA rank (pretrained models)"),
    lora_alpha: Optional[int] = typer.Option(None, help="LoRA alpha (pretrained models)"),
    vision: Optional[str] = typer.Option(None, help="pretrained models' vision tower: lora (the paper's: adapters on "
                                                    "its linear layers) | full (every weight) | frozen; merger frozen"),
    no_language_plans: bool = typer.Option(False, "--no-language-plans", help="ablation: without the language-plan data"),
    no_object_positions: bool = typer.Option(False, "--no-object-positions", help="ablation: without the object-position data"),
    no_last_step: bool = typer.Option(False, "--no-last-step", help="ablation: without the previous step as input"),
    no_reason_plan: bool = typer.Option(False, "--no-reason-plan", help="ablation: one round instead of plan, then keypoint"),
    no_reason_objects: bool = typer.Option(False, "--no-reason-objects", help="ablation: no objects before the step"),
    val_every: Optional[int] = VAL_EVERY,
    decoding: Optional[str] = typer.Option(None, help="validation's decoding: grammar (default: every answer "
                                                      "parses) | free (strict parsing)"),
    resume: bool = RESUME,
    device: Optional[str] = DEVICE,
    seed: Optional[int] = SEED,
    log_with: Optional[str] = LOG_WITH,
):
    """Fine-tune the coarse task planner (Qwen2.5-VL; LoRA from pretrained weights, every weight for the tiny model)."""
    check_arguments(data_dir, val_data, out, resume, log_with)
    from clap_core.planner.config import resolve_planner_config
    from clap_core.planner.training import build_job

    cfg = resolve_planner_config(preset, config, model=model, steps=steps, epochs=epochs, batch_size=batch_size,
                                 grad_accum=grad_accum, lr=lr, lora_rank=lora_rank, lora_alpha=lora_alpha, vision=vision,
                                 val_every=val_every, device=device, decoding=decoding, no_language_plans=no_language_plans,
                                 no_object_positions=no_object_positions, no_last_step=no_last_step,
                                 no_reason_plan=no_reason_plan, no_reason_objects=no_reason_objects, seed=seed)
    run_training(build_job(data_dir, cfg, val_data), out, cfg.optim, resume, "planner", log_with)


def train_actor(
    data_dir: Path = DATA_ARG,
    out: Optional[Path] = typer.Option(None, help="run folder (default runs/actor, runs/rvt2 for the baseline)"),
    val_data: Optional[Path] = VAL_DATA,
    preset: str = PRESET,
    config: Optional[Path] = CONFIG,
    encoders: Optional[str] = typer.Option(None, help="pretrained (SigLIP + DINOv2) | scratch (RVT-2's patchify)"),
    siglip: Optional[str] = typer.Option(None, help="tiny | a Hugging Face id | a local folder"),
    dinov2: Optional[str] = typer.Option(None, help="tiny | a Hugging Face id | a local folder"),
    actor_inputs: Optional[str] = typer.Option(None, "--actor-inputs", help="ablation of the pretrained encoders' "
                                               "inputs: rgb | rgbd (+ DINOv2 on depth) | rgbd+pos (+ 3D position "
                                               "embedding: CLAP's)"),
    baseline: Optional[str] = typer.Option(None, help="rvt2: RVT-2's coarse + fine stages, from scratch, on the task description"),
    steps: Optional[int] = STEPS,
    epochs: Optional[float] = EPOCHS,
    batch_size: Optional[int] = BATCH,
    lr: Optional[float] = LR,
    val_every: Optional[int] = VAL_EVERY,
    resume: bool = RESUME,
    device: Optional[str] = DEVICE,
    seed: Optional[int] = SEED,
    log_with: Optional[str] = LOG_WITH,
):
    """Train the fine-grained action predictor (or, with --baseline rvt2, the RVT-2 baseline)."""
    out = out or Path("runs") / ("rvt2" if baseline == "rvt2" else "actor")
    check_arguments(data_dir, val_data, out, resume, log_with)
    from clap_core.actor.training import build_job, resolve_actor_config

    cfg = resolve_actor_config(preset, config, encoders=encoders, siglip=siglip, dinov2=dinov2, inputs=actor_inputs,
                               baseline=baseline,
                               steps=steps, epochs=epochs, batch_size=batch_size, lr=lr, val_every=val_every,
                               device=device, seed=seed)
    run_training(build_job(data_dir, cfg, val_data), out, cfg.optim, resume, cfg.baseline or "actor", log_with)
