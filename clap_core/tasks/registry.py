"""Registry of task families keyed by GemBench names, and lenient resolution of variation names."""

from __future__ import annotations

import difflib
import importlib
import pkgutil
import re

from ..errors import UnknownTaskError
from .base import Task
from .levels import LEVELS

_TASKS: dict[str, type[Task]] = {}
_loaded = False
# Modules of this package that hold the task API and its machinery, not task families.
_INFRASTRUCTURE = {"base", "colors", "env", "gym_env", "levels", "registry", "scene", "skills"}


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


def is_free_text(name: str) -> bool:
    """Whether `name` is a user's own words rather than a variation id or task name: `resolve` matches it to
    the closest scene, but a language-conditioned policy is handed the words as typed."""
    key = _normalise(name)
    return key not in all_variations() and key not in {vid.partition("+")[0] for vid in all_variations()}


def resolve(name: str) -> str:
    """The variation id a user meant: an exact id (`open_drawer+0`), a task name (`open_drawer`, its
    first variation), or free text ("open drawer", "the top drawer") matched to the closest variation
    by its name and instructions. Unknown names raise UnknownTaskError with the closest suggestions."""
    ids = all_variations()
    key = _normalise(name)
    if key in ids:
        return key
    by_task = {vid.partition("+")[0]: vid for vid in reversed(ids)}
    if key in by_task:
        return by_task[key]
    # free text: score against each variation's name and canonical instruction
    words = set(key.replace("+", "_").split("_")) - {"the", "a", "an", "to", "of", "on", "in"}
    best, best_score = None, 0.0
    for vid in ids:
        task = make_task(vid)
        text = _normalise(vid.partition("+")[0] + " " + " ".join(task.instructions()[:1]))
        vocab = set(text.split("_"))
        if not words:
            break
        score = len(words & vocab) / len(words) + 0.01 * difflib.SequenceMatcher(None, key, text).ratio()
        if score > best_score:
            best, best_score = vid, score
    if best is not None and best_score >= 0.99:  # every word of the query appears
        return best
    suggestions = difflib.get_close_matches(key, ids + list(by_task), n=3, cutoff=0.3)
    if best is not None and best_score >= 0.5 and best not in suggestions:
        suggestions.insert(0, best)
    hint = f"; did you mean {', '.join(suggestions[:3])}?" if suggestions else ""
    raise UnknownTaskError(f"unknown task {name!r}{hint} (`clap tasks` lists them all)")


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
