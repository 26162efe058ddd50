"""The one training loop the planner and the actor share.

A model family plugs in as a `TrainingJob`; `train` owns everything else: the run folder, the seeded batch
order, gradient accumulation, clipping, warm-up + cosine schedule, an accelerate Accelerator (bf16 autocast
on CUDA; `accelerate launch` runs the same loop on several GPUs, each on its own share of every batch),
validation, checkpoints and resume.

Resume is exact: the batches of epoch e are a permutation seeded by (seed, e), a checkpoint sits on an
optimiser-step boundary and holds the optimiser, scheduler and torch RNG states, and a resumed run skips the
micro-batches already seen. A resumed run may ask for more steps (or epochs) than it was started with: the
learning rate then follows the warm-up + cosine schedule recomputed over the new total from the step reached.
Validation runs under a forked RNG, so it never changes what training draws.

The run holds its folder's lock (clap_core.folder_lock) from the first write to the end (on several
processes, the main one): a second run into the same folder is refused, and only the holder repairs an
interrupted checkpoint swap.
"""

from __future__ import annotations

import contextlib
import math
import time
from pathlib import Path
from typing import Callable, Protocol

import numpy as np
import torch

from ..errors import ClapError, UsageError
from ..config import config_dict
from ..files import write_json_atomic
from ..folder_lock import FolderLock
from ..provenance import provenance
from ..validation import prepare_output_dir
from . import run_dir as rd
from . import trackers
from .config import OptimConfig
from .model_card import write_model_card


class TrainingJob(Protocol):
    kind: str  # "planner" | "actor"

    def config_dict(self) -> dict: ...
    def build_model(self) -> torch.nn.Module: ...
    def trainable_parameters(self, model: torch.nn.Module) -> list[torch.nn.Parameter]: ...
    def train_dataset(self) -> torch.utils.data.Dataset: ...
    def val_dataset(self) -> torch.utils.data.Dataset | None: ...
    def collate(self, samples: list) -> dict: ...
    # must run the model through its forward (model(...)): under several GPUs it is wrapped for gradient sync
    def loss(self, model: torch.nn.Module, batch: dict) -> tuple[torch.Tensor, dict[str, float]]: ...
    def validate(self, model: torch.nn.Module, loader) -> dict[str, float]: ...
    def save_model(self, model: torch.nn.Module, directory: Path) -> None: ...
    def load_model(self, directory: Path) -> torch.nn.Module: ...


def lr_factor(step: int, total: int, warmup: int, min_ratio: float) -> float:
    """Linear warm-up over `warmup` steps, then cosine from 1 to `min_ratio` at `total`."""
    if step < warmup:
        return (step + 1) / warmup
    progress = min(1.0, (step - warmup) / max(1, total - warmup))
    return min_ratio + (1 - min_ratio) * 0.5 * (1 + math.cos(math.pi * progress))


def make_optimizer(params: list[torch.nn.Parameter], cfg: OptimConfig) -> torch.optim.Optimizer:
    if not params:
        raise ClapError("the job has no trainable parameters")
    if cfg.optimizer == "lamb":
        from timm.optim import Lamb
        # clipping is the loop's (clip_grad); LAMB's own global-norm clip would apply it twice
        return Lamb(params, lr=cfg.lr, weight_decay=cfg.weight_decay, max_grad_norm=None)
    return torch.optim.AdamW(params, lr=cfg.lr, weight_decay=cfg.weight_decay)


class EpochBatches(torch.utils.data.Sampler):
    """Micro-batches of one epoch, in the order seeded by (seed, epoch), from micro-batch `start` on; with
    several processes each takes its slice of every global batch."""

    def __init__(self, size: int, batch_size: int, seed: int, epoch: int, start: int = 0, rank: int = 0,
                 world: int = 1):
        self.order = np.random.default_rng([seed, epoch]).permutation(size)
        self.batch_size, self.start, self.rank, self.world = batch_size, start, rank, world

    def __len__(self) -> int:
        return max(0, micro_batches_per_epoch(len(self.order), self.batch_size, self.world) - self.start)

    def __iter__(self):
        span = self.batch_size * self.world
        for b in range(self.start, self.start + len(self)):
            chunk = self.order[b * span:(b + 1) * span]
            mine = chunk[self.rank * self.batch_size:(self.rank + 1) * self.batch_size]
            yield (mine if len(mine) else chunk[:1]).tolist()  # a short last batch: every rank gets work


def micro_batches_per_epoch(size: int, batch_size: int, world: int = 1) -> int:
    return -(-size // (batch_size * world))


def _to_device(batch, device):
    if isinstance(batch, torch.Tensor):
        return batch.to(device, non_blocking=True)
    if isinstance(batch, dict):
        return {k: _to_device(v, device) for k, v in batch.items()}
    if isinstance(batch, list):
        return [_to_device(v, device) for v in batch]
    return batch


def _accelerator(cfg: OptimConfig, **options):
    from accelerate import Accelerator

    if cfg.device == "cuda" and not torch.cuda.is_available():
        raise UsageError("--device cuda asked for, but torch sees no CUDA device")
    use_cuda = cfg.device != "cpu" and torch.cuda.is_available()
    bf16 = use_cuda and torch.cuda.is_bf16_supported()
    return Accelerator(cpu=not use_cuda, mixed_precision="bf16" if bf16 else "no", **options)


def _loader(dataset, sampler, job, cfg: OptimConfig, epoch: int):
    # its own generator: a loader drawn from the global one would shift the training RNG on every resume
    generator = torch.Generator().manual_seed(cfg.seed * 1_000_003 + epoch)
    return torch.utils.data.DataLoader(dataset, batch_sampler=sampler, collate_fn=job.collate,
                                       num_workers=cfg.num_workers, generator=generator)


def validation_loader(dataset, job, cfg: OptimConfig):
    batches = [list(range(i, min(i + cfg.batch_size, len(dataset)))) for i in range(0, len(dataset), cfg.batch_size)]
    return torch.utils.data.DataLoader(dataset, batch_sampler=batches, collate_fn=job.collate,
                                       num_workers=cfg.num_workers, generator=torch.Generator().manual_seed(cfg.seed))


def train(job: TrainingJob, run_dir: Path | str, optim: OptimConfig, resume: bool = False,
          progress: Callable[[dict], None] | None = None, log_with: str | None = None) -> dict:
    """Train `job` into `run_dir`; returns the last validation metrics (or the last logged losses).
    `progress(event)` is called after every optimiser step with step, total, loss, samples_per_s.
    `log_with`: a tracker (`trackers.TRACKERS`) that gets every metrics line too."""
    run_dir = Path(run_dir)
    log_with = trackers.check_log_with(log_with)
    accelerator = _accelerator(optim, **trackers.accelerator_options(log_with, run_dir))
    lock = FolderLock(run_dir, "run folder")
    try:
        if accelerator.is_main_process and run_dir.is_dir():
            lock.acquire()
            rd.recover(run_dir)
        accelerator.wait_for_everyone()
        return _train(job, run_dir, optim, resume, progress, accelerator, lock, log_with)
    finally:
        lock.release()


def _train(job: TrainingJob, run_dir: Path, optim: OptimConfig, resume: bool, progress, accelerator,
           lock: FolderLock, log_with: str | None) -> dict:
    config = {"kind": job.kind, "job": job.config_dict(), "optim": config_dict(optim)}
    resuming = rd.prepare(run_dir, config, resume)
    # datasets and model are built before anything is written: a bad dataset or model leaves no run folder
    train_set, val_set = job.train_dataset(), job.val_dataset()
    if len(train_set) == 0:
        raise UsageError("the training dataset is empty")
    torch.manual_seed(optim.seed)
    model = job.load_model(rd.model_dir(run_dir)) if resuming else job.build_model()
    params = job.trainable_parameters(model)
    optimizer = make_optimizer(params, optim)

    world, rank = accelerator.num_processes, accelerator.process_index
    per_epoch = micro_batches_per_epoch(len(train_set), optim.batch_size, world)
    total = optim.steps or max(1, math.ceil(optim.epochs * per_epoch / optim.grad_accum))
    scheduler = torch.optim.lr_scheduler.LambdaLR(
        optimizer, lambda s: lr_factor(s, total, optim.warmup_steps, optim.min_lr_ratio))
    step = 0
    if resuming:
        state = rd.read_state(run_dir)
        optimizer.load_state_dict(state["optimizer"])
        scheduler.load_state_dict(state["scheduler"])
        torch.set_rng_state(state["torch_rng"])
        if torch.cuda.is_available() and state.get("cuda_rng") is not None:
            torch.cuda.set_rng_state_all(state["cuda_rng"])
        step = state["step"]
        if step > total:
            raise UsageError(f"{run_dir} is at step {step}, past the {total} steps asked: resume with more steps")
        if step == total:  # a finished run asked for no more steps: its folder stays as it is, provenance included
            return {}
        # a longer run (--steps/--epochs): the schedule continues over the new total from this step
        for group, base_lr in zip(optimizer.param_groups, scheduler.base_lrs):
            group["lr"] = base_lr * lr_factor(step, total, optim.warmup_steps, optim.min_lr_ratio)
    model, optimizer = accelerator.prepare(model, optimizer)

    if accelerator.is_main_process:
        prepare_output_dir(run_dir, "run folder")
        lock.acquire()  # a new folder: taken as it is created (another run that made it first refuses this one)
        write_json_atomic(run_dir / rd.CONFIG, config | {rd.PROVENANCE: provenance()})
        if resuming:
            rd.truncate_metrics(run_dir, step)
        elif (run_dir / rd.METRICS).exists():
            (run_dir / rd.METRICS).unlink()
    trackers.start_trackers(accelerator, log_with, run_dir, config)

    def record(row: dict) -> None:  # metrics.jsonl is the record; a tracker gets the same line
        if accelerator.is_main_process:
            rd.append_metrics(run_dir, row)
        with trackers.tracker_errors(log_with, f"failed at step {row['step']}"):
            accelerator.log({k: v for k, v in row.items() if k != "step"}, step=row["step"])

    def save():
        accelerator.wait_for_everyone()
        if not accelerator.is_main_process:
            return
        unwrapped = accelerator.unwrap_model(model)

        def write_model(folder: Path):
            job.save_model(unwrapped, folder)
            write_model_card(folder, config, step, total, latest_validation)

        def write_state(path: Path):
            torch.save({"optimizer": optimizer.state_dict(), "scheduler": scheduler.state_dict(),
                        "torch_rng": torch.get_rng_state(),
                        "cuda_rng": torch.cuda.get_rng_state_all() if torch.cuda.is_available() else None,
                        "step": step}, path)
        rd.save_checkpoint(run_dir, write_model, write_state)
        rd.plot_curves(run_dir)

    def validate() -> dict:
        if val_set is None or len(val_set) == 0:
            return {}
        unwrapped = accelerator.unwrap_model(model)
        unwrapped.eval()
        with torch.random.fork_rng(devices=[]), torch.no_grad(), accelerator.autocast():
            metrics = job.validate(unwrapped, _DeviceLoader(validation_loader(val_set, job, optim), accelerator.device))
        unwrapped.train()
        row = {"step": step, **{f"val/{k}": float(v) for k, v in metrics.items()}}
        record(row)
        latest_validation.clear()
        latest_validation.update(row)
        return row

    last: dict = {}
    latest_validation: dict = {}  # for the model card
    model.train()
    micro = step * optim.grad_accum
    window_loss, window_parts, window_samples, window_start = 0.0, {}, 0, time.perf_counter()
    while step < total:
        epoch, offset = divmod(micro, per_epoch)
        if hasattr(train_set, "set_epoch"):
            train_set.set_epoch(epoch)
        sampler = EpochBatches(len(train_set), optim.batch_size, optim.seed, epoch, offset, rank, world)
        for batch in _loader(train_set, sampler, job, optim, epoch):
            batch = _to_device(batch, accelerator.device)
            syncs = (micro + 1) % optim.grad_accum == 0
            context = accelerator.no_sync(model) if not syncs and world > 1 else contextlib.nullcontext()
            with context, accelerator.autocast():
                loss, parts = job.loss(model, batch)
                if not torch.isfinite(loss):
                    raise ClapError(f"the training loss became {loss.item()} at step {step}: lower --lr or check the data")
                accelerator.backward(loss / optim.grad_accum)
            window_loss += loss.item() / optim.grad_accum
            for k, v in parts.items():
                window_parts[k] = window_parts.get(k, 0.0) + float(v) / optim.grad_accum
            window_samples += optim.batch_size
            micro += 1
            if not syncs:
                continue
            if optim.clip_grad is not None:
                accelerator.clip_grad_norm_(params, optim.clip_grad)
            optimizer.step()
            scheduler.step()
            optimizer.zero_grad(set_to_none=True)
            step += 1
            elapsed = time.perf_counter() - window_start
            event = {"step": step, "total": total, "epoch": micro / per_epoch, "lr": scheduler.get_last_lr()[0],
                     "loss": window_loss, **window_parts, "samples_per_s": window_samples * world / max(elapsed, 1e-9)}
            if progress is not None and accelerator.is_main_process:
                progress(event)
            if step % optim.log_every == 0 or step == total:
                record({k: v for k, v in event.items() if k != "total"})
                last = event
            window_loss, window_parts, window_samples, window_start = 0.0, {}, 0, time.perf_counter()
            if (optim.val_every and step % optim.val_every == 0) or step == total:
                last = validate() or last
            if (optim.save_every and step % optim.save_every == 0) or step == total:
                save()
            if step == total:
                break
    if log_with:
        accelerator.end_training()  # closes the tracker's run
    return last


class _DeviceLoader:
    """A validation loader whose batches arrive on the training device."""

    def __init__(self, loader, device):
        self.loader, self.device = loader, device

    def __iter__(self):
        for batch in self.loader:
            yield _to_device(batch, self.device)

    def __len__(self):
        return len(self.loader)
