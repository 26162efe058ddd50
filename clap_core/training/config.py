"""What every training run shares: the optimiser settings (the `optim:` section of a training YAML) and the
resolution of a job config from a preset, a user's YAML file and command-line overrides."""

from __future__ import annotations

import dataclasses
from pathlib import Path
from typing import Any, TypeVar

from ..config import read_yaml, typed_values
from ..errors import UsageError

C = TypeVar("C")

PRESETS_DIR = Path(__file__).resolve().parents[2] / "examples" / "configs"
OPTIMIZERS = ("adamw", "lamb")
DEVICES = ("auto", "cpu", "cuda")


@dataclasses.dataclass(frozen=True)
class OptimConfig:
    """Batch size is per device: `accelerate launch` on N GPUs trains with N x batch_size x grad_accum samples
    per optimiser step."""

    lr: float = 3e-4
    batch_size: int = 8
    grad_accum: int = 1
    steps: int | None = None  # optimiser steps; None: `epochs` passes over the training data
    epochs: float | None = 1.0
    warmup_steps: int = 0  # linear warm-up, then cosine decay to lr * min_lr_ratio
    min_lr_ratio: float = 0.01
    weight_decay: float = 0.0
    clip_grad: float | None = 1.0  # max gradient norm; None: no clipping
    optimizer: str = "adamw"  # adamw | lamb (timm's LAMB, as RVT-2)
    val_every: int = 0  # optimiser steps between validations; 0: only at the end
    log_every: int = 10
    save_every: int = 0  # optimiser steps between checkpoints; 0: only at the end
    seed: int = 0
    device: str = "auto"  # auto | cpu | cuda
    num_workers: int = 0  # DataLoader worker processes

    def __post_init__(self):
        problems = []
        if not self.lr > 0:
            problems.append(f"lr must be positive, got {self.lr}")
        for name in ("batch_size", "grad_accum", "log_every"):
            if getattr(self, name) < 1:
                problems.append(f"{name} must be at least 1, got {getattr(self, name)}")
        for name in ("warmup_steps", "val_every", "save_every", "num_workers", "seed"):
            if getattr(self, name) < 0:
                problems.append(f"{name} must not be negative, got {getattr(self, name)}")
        if self.steps is None and self.epochs is None:
            problems.append("set steps or epochs")
        if self.steps is not None and self.steps < 1:
            problems.append(f"steps must be at least 1, got {self.steps}")
        if self.steps is None and self.epochs is not None and not self.epochs > 0:
            problems.append(f"epochs must be positive, got {self.epochs}")
        if not 0 <= self.min_lr_ratio <= 1:
            problems.append(f"min_lr_ratio must lie in [0, 1], got {self.min_lr_ratio}")
        if self.clip_grad is not None and not self.clip_grad > 0:
            problems.append(f"clip_grad must be positive or null, got {self.clip_grad}")
        if self.optimizer not in OPTIMIZERS:
            problems.append(f"optimizer must be one of {', '.join(OPTIMIZERS)}, got {self.optimizer!r}")
        if self.device not in DEVICES:
            problems.append(f"device must be one of {', '.join(DEVICES)}, got {self.device!r}")
        if problems:
            raise ValueError("; ".join(problems))



def preset_path(kind: str, preset: str) -> Path:
    """examples/configs/<kind>-<preset>.yaml, e.g. planner-cpu.yaml."""
    path = PRESETS_DIR / f"{kind}-{preset}.yaml"
    if not path.is_file():
        known = sorted(p.stem.removeprefix(f"{kind}-") for p in PRESETS_DIR.glob(f"{kind}-*.yaml"))
        raise UsageError(f"unknown {kind} preset {preset!r}; available: {', '.join(known) or 'none found in ' + str(PRESETS_DIR)}")
    return path


def _build(cls: type[C], values: dict[str, Any], where: str, origins: dict[str, str] | None = None,
           prefix: str = "", strict: bool = False) -> C:
    """A dataclass from a mapping, nested dataclass fields from nested mappings, each value typed by its
    field's annotation (`origins`: dotted field name -> the file or flags it came from, for the errors;
    `strict`: as typed_values); unknown keys are an error."""
    fields = {f.name: f for f in dataclasses.fields(cls)}
    unknown = sorted(set(values) - set(fields))
    if unknown:
        raise UsageError(f"unknown config field(s) {', '.join(unknown)} in {where}; known: {', '.join(sorted(fields))}")
    kwargs = {}
    for name, value in values.items():
        nested_cls = _dataclass_type(cls, name)
        if nested_cls is not None and isinstance(value, dict):
            value = _build(nested_cls, value, f"{where}.{name}", origins, f"{prefix}{name}.", strict)
        kwargs[name] = value
    kwargs = typed_values(cls, kwargs, origins, prefix, strict)
    try:
        return cls(**kwargs)
    except (TypeError, ValueError) as e:
        raise UsageError(f"bad {where} value: {e}") from None


def _dataclass_type(cls, name: str):
    """The dataclass type of field `name` of `cls`, if it is one (resolving string annotations)."""
    import typing
    hint = typing.get_type_hints(cls).get(name)
    for candidate in (hint, *typing.get_args(hint)):
        if dataclasses.is_dataclass(candidate):
            return candidate
    return None


def _merge(base: dict, update: dict, origins: dict[str, str] | None = None, source: str = "", prefix: str = "") -> dict:
    """`update` over `base`, nested mappings merged; `origins` records the source of each value set."""
    out = dict(base)
    for key, value in update.items():
        if isinstance(value, dict):
            under = out.get(key)
            out[key] = _merge(under if isinstance(under, dict) else {}, value, origins, source, f"{prefix}{key}.")
        else:
            out[key] = value
        if origins is not None:
            origins[prefix + key] = source
    return out


def resolve_job_config(cls: type[C], kind: str, preset: str | None = "cpu", config: Path | None = None,
                       overrides: dict[str, Any] | None = None, optim_overrides: dict[str, Any] | None = None) -> C:
    """Defaults, then the preset's YAML, then the user's YAML, then every override that is not None (the
    command line); `optim:` sections and `optim_overrides` go to the nested OptimConfig."""
    values: dict[str, Any] = {}
    origins: dict[str, str] = {}
    if preset is not None:
        path = preset_path(kind, preset)
        values = _merge(values, read_yaml(path), origins, str(path))
    if config is not None:
        values = _merge(values, read_yaml(config), origins, str(config))
    values = _merge(values, {k: v for k, v in (overrides or {}).items() if v is not None}, origins, "the command line")
    optim = {k: v for k, v in (optim_overrides or {}).items() if v is not None}
    if "steps" in optim:  # an explicit step count replaces the preset's epochs, and the other way round
        optim.setdefault("epochs", None)
    elif "epochs" in optim:
        optim["steps"] = None
    if optim:
        values["optim"] = _merge(values.get("optim", {}), optim, origins, "the command line", "optim.")
    return _build(cls, values, f"{kind} config", origins)


def from_plain(cls: type[C], values, where: str) -> C:
    """Inverse of `config_dict`, for a config saved as JSON in a folder (a checkpoint's, a run's): typed
    strictly and range-checked as a YAML file's values are, any problem a UsageError naming `where` (the
    file); names this version no longer has are dropped, so that older folders still load."""
    origins: dict[str, str] = {}

    def known(klass, vals, prefix: str) -> dict:
        if not isinstance(vals, dict):
            raise UsageError(f"{where}: {prefix.rstrip('.') or 'the config'} is {type(vals).__name__}, not an object "
                             "of settings")
        out = {}
        for f in dataclasses.fields(klass):
            if f.name in vals:
                value, nested = vals[f.name], _dataclass_type(klass, f.name)
                origins[prefix + f.name] = where
                out[f.name] = known(nested, value, f"{prefix}{f.name}.") if nested and value is not None else value
        return out

    return _build(cls, known(cls, values, ""), where, origins, strict=True)
