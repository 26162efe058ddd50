"""Configuration as dataclasses: loadable from YAML, overridable field by field, saved as resolved.

Values are typed by the fields' annotations (pydantic's TypeAdapter), before the dataclass checks its
ranges: `3e-4` (a string to YAML) is a float, `10.5` or `true` for an integer field and `.inf` / `.nan`
anywhere are refused, naming the field and the file it came from."""

from __future__ import annotations

import dataclasses
import functools
import json
import types
import typing
from pathlib import Path
from typing import Any, TypeVar

import yaml

from .errors import UsageError

C = TypeVar("C")


def resolve_config(cls: type[C], yaml_path: Path | None = None, **overrides: Any) -> C:
    """Defaults, then the YAML file's values, then every override that is not None (the command line).
    Every problem with them is a UsageError (exit code 2)."""
    values: dict[str, Any] = read_yaml(yaml_path) if yaml_path is not None else {}
    given = {k: v for k, v in overrides.items() if v is not None}
    origins = {k: str(yaml_path) for k in values} | {k: "the command line" for k in given}
    values.update(given)
    known = {f.name for f in dataclasses.fields(cls)}
    unknown = sorted(set(values) - known)
    if unknown:
        raise UsageError(f"unknown config field(s) {', '.join(unknown)} for {cls.__name__}; known: {', '.join(sorted(known))}")
    try:
        return cls(**typed_values(cls, values, origins))
    except UsageError:
        raise
    except (TypeError, ValueError) as e:
        raise UsageError(f"bad {cls.__name__} value: {e}") from None


_TYPE_WORDS = {int: "an integer", float: "a number", str: "text", bool: "true or false", type(None): "null"}


def _type_words(hint) -> str:
    """`int | None` -> "an integer or null", for the user."""
    if hint in _TYPE_WORDS:
        return _TYPE_WORDS[hint]
    origin = typing.get_origin(hint)
    if origin in (tuple, list):
        return "a list"
    if origin in (typing.Union, types.UnionType):
        return " or ".join(_type_words(a) for a in typing.get_args(hint))
    return str(hint).replace("typing.", "")


def _admits_bool(hint) -> bool:
    return hint is bool or hint is Any or any(_admits_bool(a) for a in typing.get_args(hint))


@functools.cache
def _adapter(hint):
    from pydantic import ConfigDict, TypeAdapter
    # numbers become strings where a field is text (`level: 3`); infinities and NaN are never a setting
    return TypeAdapter(hint, config=ConfigDict(allow_inf_nan=False, coerce_numbers_to_str=True))


def typed_values(cls, values: dict[str, Any], origins: dict[str, str] | None = None, prefix: str = "",
                 strict: bool = False) -> dict:
    """`values` for the fields of dataclass `cls`, each converted to its annotated type; a value that is
    not of it is a UsageError naming the field (`prefix` + name) and where it came from (`origins`, by the
    same dotted name). Dataclass-valued fields are left to the caller (built from their own mapping).
    `strict`: values read from JSON, which has types of its own, are taken only as they are ("112" is no
    integer), lists becoming tuples where a field is one."""
    from pydantic import ValidationError

    hints = typing.get_type_hints(cls)
    typed = {}
    for name, value in values.items():
        hint, where = hints.get(name, Any), (origins or {}).get(prefix + name)
        if dataclasses.is_dataclass(value) or any(dataclasses.is_dataclass(a) for a in (hint, *typing.get_args(hint))):
            typed[name] = value
            continue
        problem = None
        if isinstance(value, bool) and not _admits_bool(hint):
            problem = "a boolean is no number here"
        else:
            try:
                value = (_adapter(hint).validate_json(json.dumps(value), strict=True) if strict
                         else _adapter(hint).validate_python(value))
            except ValidationError as e:
                problem = "; ".join(err["msg"] for err in e.errors()[:2])
        if problem is not None:
            raise UsageError(f"config field {prefix}{name}{f' in {where}' if where else ''} must be {_type_words(hint)}, "
                             f"got {value!r} ({problem[0].lower() + problem[1:]})")
        typed[name] = value
    return typed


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
