"""Checks and parsers for what a user types or writes in a config file, shared by every command and config.

Each raises `UsageError` (exit code 2) with one line that names the option and the value, and none writes
anything: a command validates all of its input, then `prepare_output_dir` creates its folders, then work
starts. Configs call the value checks in `__post_init__`, so a YAML file is held to the same rules as flags.
"""

from __future__ import annotations

import json
import re
import tempfile
from pathlib import Path
from typing import Iterable, Sequence

from .errors import CorruptDataError, UsageError

LEVEL_FORMS = "1..4, l1..l4 or train"
VIDEO_SUFFIXES = (".mp4", ".mkv", ".mov", ".avi")  # containers imageio-ffmpeg writes H.264 into


def parse_level(value: str | int) -> str:
    """GemBench level as the registry names it: "train", or "l1".."l4" from `3`, "3", "L3", "l3"."""
    text = str(value).strip().lower()
    if text == "train":
        return text
    number = text[1:] if text.startswith("l") else text
    if number in ("1", "2", "3", "4"):
        return f"l{number}"
    raise UsageError(f"unknown level {value!r}; a level is {LEVEL_FORMS}")


def parse_names(values: Sequence[str] | None, option: str = "--tasks") -> tuple[str, ...] | None:
    """`--tasks a,b --tasks c` -> (a, b, c); None when the option was not given. Given but naming nothing
    (`--tasks ""`, `--tasks ,`) is an error rather than "everything"."""
    if values is None:
        return None
    names = tuple(n.strip() for v in values for n in str(v).split(",") if n.strip())
    if not names:
        raise UsageError(f"{option} names no variation; give variation ids or task names, comma separated")
    return names


def check_seed(value: int, name: str = "seed") -> int:
    if isinstance(value, bool) or not isinstance(value, int):
        raise UsageError(f"{name} must be an integer, got {value!r}")
    if value < 0:
        raise UsageError(f"{name} must be >= 0 (a simulator seed), got {value}")
    return value


def check_seeds(values: Iterable[int], name: str = "seeds") -> tuple[int, ...]:
    """A non-empty list of distinct non-negative integer seeds."""
    seeds = tuple(check_seed(v, f"each of {name}") for v in values)
    if not seeds:
        raise UsageError(f"{name} needs at least one seed")
    repeated = sorted({s for s in seeds if seeds.count(s) > 1})
    if repeated:
        raise UsageError(f"{name} lists {', '.join(map(str, repeated))} more than once")
    return seeds


def parse_seed_list(text: str | None, option: str = "--seeds") -> tuple[int, ...] | None:
    """"200,300" -> (200, 300); None when the option was not given."""
    if text is None:
        return None
    parts = [p.strip() for p in text.split(",")]
    try:
        seeds = [int(p) for p in parts]
    except ValueError:
        raise UsageError(f"{option} takes integers separated by commas, got {text!r}") from None
    return check_seeds(seeds, option)


def check_selection(level: str | None, tasks: Sequence[str] | None) -> None:
    """--level and --tasks both say what to run: refused together rather than one silently ignored."""
    if level is not None and tasks:
        raise UsageError("--tasks and --level are exclusive: --tasks names the variations itself "
                         "(use `clap tasks --level N` to list a level's variations)")


# a count a command turns into a list of jobs: far past any benchmark's (GemBench: 20 episodes a variation), short
# of what would exhaust memory before the first job runs
MAX_COUNT = 100_000


def check_at_least(name: str, value: int, low: int, high: int = MAX_COUNT) -> None:
    if isinstance(value, bool) or not isinstance(value, int) or value < low:
        raise UsageError(f"{name} must be an integer >= {low}, got {value!r}")
    if value > high:
        raise UsageError(f"{name} must be at most {high}, got {value}")


def _nearest_existing(path: Path) -> Path:
    path = path.absolute()
    while not path.exists() and path != path.parent:
        path = path.parent
    return path


def check_output_dir(path: Path | str, what: str = "output folder") -> Path:
    """Refuse a folder that cannot be created or written, before anything is written: an existing
    non-folder, a path through a file, a place the user or the filesystem does not let us write (checked
    by creating an anonymous temporary file in the nearest existing folder: nothing stays behind)."""
    path = Path(path)
    if path.exists() and not path.is_dir():
        raise UsageError(f"{what} {path} exists and is not a folder")
    base = _nearest_existing(path)
    if not base.is_dir():
        raise UsageError(f"{what} {path} cannot be created: {base} is a file, not a folder")
    try:
        with tempfile.TemporaryFile(dir=base):
            pass
    except OSError as e:
        raise UsageError(f"{what} {path} cannot be written ({base}: {e.strerror or e})") from None
    return path


def prepare_output_dir(path: Path | str, what: str = "output folder") -> Path:
    """`check_output_dir`, then create it (with its parents)."""
    path = check_output_dir(path, what)
    try:
        path.mkdir(parents=True, exist_ok=True)
    except OSError as e:
        raise UsageError(f"{what} {path} cannot be created ({e.strerror or e})") from None
    return path


def check_video_path(path: Path | str, option: str = "--render") -> Path:
    """A video file to write: a known container suffix, not a folder, in a folder that can be written."""
    path = Path(path)
    if path.suffix.lower() not in VIDEO_SUFFIXES:
        raise UsageError(f"{option} {path}: a video file name ends in {', '.join(VIDEO_SUFFIXES)}")
    if path.is_dir():
        raise UsageError(f"{option} {path} is a folder; give a file name")
    check_output_dir(path.parent, f"{option} folder")
    return path


# what ray.init takes: a local Ray, the cluster this machine is part of, Ray Client, or a head node's GCS port
RAY_ADDRESS = re.compile(r"local|auto|ray://[\w.-]+(:\d+)?|[\w.-]+:\d+")


def check_ray(address: str | None, workers: int) -> None:
    """--ray takes a Ray address and replaces --workers (Ray runs a task on every CPU it has)."""
    if address is None:
        return
    if not isinstance(address, str) or not RAY_ADDRESS.fullmatch(address):
        raise UsageError(f"--ray takes a Ray address: local, auto, ray://HEAD:10001 or HEAD:6379, got {address!r}")
    if workers != 1:
        raise UsageError("--ray and --workers are exclusive: Ray runs a task on every CPU of the cluster")


def check_model_servers(count: int | None, address: str | None, served: list[str]) -> None:
    """--model-servers: a whole number >= 0, under --ray only, for a policy with learned models (`served`, the
    options naming them)."""
    if count is None:
        return
    if isinstance(count, bool) or not isinstance(count, int) or count < 0:
        raise UsageError(f"model_servers must be a whole number >= 0 (0: every Ray task loads its own models), "
                         f"got {count!r}")
    if address is None:
        raise UsageError("--model-servers applies to --ray (without it the workers load the models themselves)")
    if count and not served:
        raise UsageError("--model-servers: this policy has no learned model to serve "
                         "(the expert and oracles need none)")


def check_no_custom_code(source: str | Path, what: str) -> None:
    """A model folder from someone else may carry Python for transformers to import (`auto_map` in a config,
    .py files beside it); clap never runs a folder's code, so such a folder is refused with one line, never
    prompted for. Hugging Face ids are loaded with trust_remote_code=False, which refuses the same."""
    folder = Path(source)
    if not folder.is_dir():
        return
    for path in sorted(folder.iterdir()):
        if path.suffix == ".py":
            raise UsageError(f"{what} {folder} holds Python code ({path.name}); clap runs no code from a model folder")
        if path.suffix == ".json" and path.is_file() and not path.is_symlink():
            try:
                content = json.loads(path.read_text())
            except (json.JSONDecodeError, UnicodeDecodeError, OSError):
                continue  # the loader reports a damaged file
            if isinstance(content, dict) and "auto_map" in content:
                raise UsageError(f"{what} {folder} asks to run custom code (auto_map in {path.name}); clap runs no "
                                 "code from a model folder")


def safetensors_shapes(path: Path) -> dict[str, tuple[int, ...]]:
    """The tensors a .safetensors file holds and their shapes, from its header alone: nothing is loaded."""
    from safetensors import SafetensorError, safe_open

    try:
        with safe_open(str(path), "pt") as f:
            return {name: tuple(f.get_slice(name).get_shape()) for name in f.keys()}
    except (OSError, SafetensorError) as e:
        raise CorruptDataError(f"{path} is damaged: no readable safetensors file ({str(e).splitlines()[0][:160]})") from None


def check_weights_fit(path: Path, skeleton, by_name: bool = True) -> None:
    """`skeleton`, the model a checkpoint's config describes built on the meta device (nothing allocated), against
    the weights file's header, so that a config describing another model (an absurd size included) or weights
    with tensors missing or extra are refused before anything is allocated: with `by_name`, the same tensors in
    the same shapes; without (a file whose names its loader converts, as transformers does), as many numbers.
    A weight tied to another (the same tensor under two names) is stored once, under either."""
    import math

    found = safetensors_shapes(path)
    tensors = skeleton.state_dict(keep_vars=True)
    tied: dict[int, list[str]] = {}
    for name, tensor in tensors.items():
        tied.setdefault(id(tensor), []).append(name)
    if not by_name:
        wanted = sum(tensors[names[0]].numel() for names in tied.values())
        held = sum(math.prod(shape) for shape in found.values())
        if wanted != held:
            raise CorruptDataError(f"{path} holds {held} weights, but the model its config.json describes has "
                                   f"{wanted}: the checkpoint is incomplete or its config is not the one it was saved "
                                   "with")
        return
    missing = [names[0] for names in tied.values() if not any(n in found for n in names)]
    extra = [name for name in found if name not in tensors]
    other = [f"{n} {found[n]} for {tuple(t.shape)}" for n, t in tensors.items()
             if n in found and found[n] != tuple(t.shape)]
    problems = [f"{len(v)} {what} (first {v[0]})" for v, what in ((missing, "tensors missing"), (extra, "tensors "
                "the model has not"), (other, "tensors of another shape")) if v]
    if problems:
        raise CorruptDataError(f"{path} does not fit the model its config.json describes: {'; '.join(problems)}")


def check_finite_weights(model, path: Path) -> None:
    """NaN or infinite weights are refused at load: they would reach every prediction."""
    import torch

    for name, tensor in model.state_dict().items():
        if tensor.is_floating_point() and not torch.isfinite(tensor).all():
            raise CorruptDataError(f"{path} holds NaN or infinite weights ({name})")


def resolve_device(device: str) -> str:
    """auto (CUDA where torch sees it, else the CPU), cpu or cuda; cuda without a CUDA device is refused."""
    if device not in ("auto", "cpu", "cuda"):
        raise UsageError(f"device must be auto, cpu or cuda, got {device!r}")
    if device == "cpu":
        return device
    import torch

    if torch.cuda.is_available():
        return "cuda"
    if device == "cuda":
        raise UsageError("--device cuda asked for, but torch sees no CUDA device")
    return "cpu"
