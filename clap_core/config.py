"""Configuration as dataclasses: loadable from YAML, overridable field by field, saved as resolved."""

from __future__ import annotations

import dataclasses
from pathlib import Path
from typing import Any, TypeVar

import yaml

from .errors import UsageError

C = TypeVar("C")


def resolve_config(cls: type[C], yaml_path: Path | None = None, **overrides: Any) -> C:
    """Defaults, then the YAML file's values, then every override that is not None (the command line).
    Every problem with them is a UsageError (exit code 2)."""
    values: dict[str, Any] = read_yaml(yaml_path) if yaml_path is not None else {}
    values.update({k: v for k, v in overrides.items() if v is not None})
    known = {f.name for f in dataclasses.fields(cls)}
    unknown = sorted(set(values) - known)
    if unknown:
        raise UsageError(f"unknown config field(s) {', '.join(unknown)} for {cls.__name__}; known: {', '.join(sorted(known))}")
    try:
        return cls(**values)
    except UsageError:
        raise
    except (TypeError, ValueError) as e:
        raise UsageError(f"bad {cls.__name__} value: {e}") from None


def read_yaml(path: Path) -> dict:
    """A config file's mapping of field names to values; any problem with the file is a UsageError."""
    path = Path(path)
    if not path.is_file():
        raise UsageError(f"config file {path} does not exist")
    try:
        loaded = yaml.safe_load(path.read_text()) or {}
    except yaml.YAMLError as e:
        raise UsageError(f"config file {path} is not valid YAML: {e}") from None
    if not isinstance(loaded, dict):
        raise UsageError(f"config file {path} must hold a mapping of field names to values")
    return loaded


def config_dict(config) -> dict:
    """JSON/YAML-ready dict of a (nested) config (tuples become lists, paths strings)."""
    def plain(v):
        if isinstance(v, (list, tuple)):
            return [plain(x) for x in v]
        if isinstance(v, dict):
            return {k: plain(x) for k, x in v.items()}
        if isinstance(v, Path):
            return str(v)
        return v
    return {k: plain(v) for k, v in dataclasses.asdict(config).items()}
