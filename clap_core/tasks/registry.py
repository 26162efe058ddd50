"""Registry of task families keyed by GemBench names, and lenient resolution of variation names."""

from __future__ import annotations

import difflib
import importlib
import pkgutil
import re
from typing import TYPE_CHECKING

from ..errors import UnknownTaskError
from .base import Task
from .levels import LEVELS

if TYPE_CHECKING:
    from .instruction_resolver import Resolution

_TASKS: dict[str, type[Task]] = {}
_loaded = False
# Modules of this package that hold the task API and its machinery, not task families.
_INFRASTRUCTURE = {"base", "colors", "env", "gym_env", "levels", "registry", "scene", "skills",
                  "training_objects"}


def register(cls: type[Task]) -> type[Task]:
    if cls.name in _TASKS and _TASKS[cls.name] is not cls:
        raise ValueError(f"two task classes are named {cls.name!r}")
    _TASKS[cls.name] = cls
    return cls


def _load_all() -> None:
    # a flag, not `if _TASKS`: importing one task module directly registers it before the others are loaded
    global _loaded
    if _loaded:
        return
    from . import __path__ as package_path

    for module in pkgutil.iter_modules(package_path):
        if module.name not in _INFRASTRUCTURE:
            importlib.import_module(f"{__package__}.{module.name}")
    _loaded = True


def task_classes() -> dict[str, type[Task]]:
    _load_all()
    return dict(_TASKS)


def all_variations() -> list[str]:
    """Every implemented variation id, in registry order."""
    return [f"{name}+{v}" for name, cls in task_classes().items() for v in cls.variations]


def is_implemented(variation_id: str) -> bool:
    name, _, var = variation_id.partition("+")
    cls = task_classes().get(name)
    return cls is not None and var.isdigit() and int(var) in cls.variations


def level_variations(level: str) -> tuple[str, ...]:
    key = level.lower()
    if key not in LEVELS:
        raise UnknownTaskError(f"unknown level {level!r}; choose one of {', '.join(LEVELS)}")
    return LEVELS[key]


def make_task(variation_id: str) -> Task:
    """A task instance from an exact id `name+N`."""
    name, _, var = variation_id.partition("+")
    cls = task_classes().get(name)
    if cls is None or not var.isdigit():
        raise UnknownTaskError(f"no task variation {variation_id!r}")
    return cls(int(var))


def _normalise(text: str) -> str:
    return re.sub(r"[^a-z0-9+]+", "_", text.lower()).strip("_")


def resolve(name: str) -> str:
    """The variation id a user meant (see `resolve_with_reason`)."""
    return resolve_with_reason(name)[0]


def resolve_with_reason(name: str) -> tuple[str, "Resolution | None"]:
    """The variation id a user meant: an exact id (`open_drawer+0`), a task name (`open_drawer`, its
    first variation), or free text ("pull open the lowest drawer") read by `instruction_resolver`, whose
    Resolution (which words matched) comes with it. Unknown or ambiguous names raise UnknownTaskError with
    the closest suggestions or the candidates."""
    ids = all_variations()
    key = _normalise(name)
    if key in ids:
        return key, None
    by_task = {vid.partition("+")[0]: vid for vid in reversed(ids)}
    task = key if key in by_task else key[:-1] if key.endswith("s") and key[:-1] in by_task else None
    if task is not None:  # a bare task name ("push button", "push buttons"): its first variation, saying so
        from .instruction_resolver import Resolution

        chosen = by_task[task]
        others = tuple(v for v in ids if v.partition("+")[0] == task and v != chosen)
        return chosen, Resolution(text=name, variation=chosen, instruction=make_task(chosen).instructions()[0],
                                  matched=(f"the task name {task}: its first variation",), twins=others,
                                  free_text=False)
    if re.fullmatch(r"[a-z0-9_]+\+\d*", key):  # meant as an id: suggest ids, not instructions
        suggestions = difflib.get_close_matches(key, ids, n=3, cutoff=0.6)
        hint = f"; did you mean {', '.join(suggestions)}?" if suggestions else ""
        raise UnknownTaskError(f"no task variation {name!r}{hint} (`clap tasks` lists them all)")
    from .instruction_resolver import resolve_instruction

    resolution = resolve_instruction(name)
    return resolution.variation, resolution


def select_variations(level: str, names: tuple[str, ...] = ()) -> list[str]:
    """What a command runs on: the named variations (resolved leniently, duplicates dropped) if any,
    else every variation of the level, which must all be implemented."""
    if names:
        return list(dict.fromkeys(resolve(n) for n in names))
    chosen = level_variations(level)
    missing = [v for v in chosen if not is_implemented(v)]
    if missing:
        raise UnknownTaskError(f"level {level} has variations not implemented yet: {', '.join(missing)}")
    return list(chosen)


def level_of(variation_id: str) -> str:
    """The benchmark level a variation belongs to ("train" for L1), or "other"."""
    return next((lvl for lvl in ("train", "l2", "l3", "l4") if variation_id in LEVELS[lvl]), "other")
