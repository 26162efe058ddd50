"""Compressed .npz archives of named arrays plus a JSON header, written atomically and read with
validation: the storage under episode files and object-scene files.

An archive may come from someone else, so nothing in it is trusted before it is checked: every member read
has its .npy header read first (no data) and must agree with the member's size in the zip directory, which
must lie within what deflate can expand the member's compressed bytes to, so a forged header never becomes
an allocation; with `specs` (the layout a dataset's meta.json gives), each member's shape and dtype kind
must match too, and the JSON header is typed field by field (`header`). Any disagreement is a
CorruptDataError naming the file and the member."""

from __future__ import annotations

import functools
import json
import math
import os
import zipfile
from pathlib import Path
from typing import Callable

import numpy as np

from ..errors import CorruptDataError
from ..files import writing

FORMAT_VERSION = 1
# A member's expected layout: per axis an exact size or a range of sizes, and the dtype kinds it may have
# (numpy's letters: "u" unsigned, "i" signed integer, "f" float, "b" bool)
Spec = tuple[tuple[int | range, ...], str]
META_BYTES = range(2, 1 << 24)  # the JSON header: a few kB in any clap file
DEFLATE_RATIO = 1032  # deflate's largest expansion: a 258-byte match in 2 bits
_KIND_WORDS = {"u": "unsigned integers", "i": "integers", "f": "floats", "b": "booleans"}
_HEADER_READERS = {(1, 0): np.lib.format.read_array_header_1_0, (2, 0): np.lib.format.read_array_header_2_0}


@functools.cache
def strict(header_type):
    """The validator of a file's JSON header (a TypedDict): types as annotated, no coercion, no NaN."""
    from pydantic import ConfigDict, TypeAdapter, with_config

    return TypeAdapter(with_config(ConfigDict(strict=True, allow_inf_nan=False))(header_type))


def write_archive(path: Path, arrays: dict[str, np.ndarray], meta: dict) -> None:
    """A temporary file in the same folder, renamed once complete: never a half-written file that looks whole."""
    path = Path(path)
    header = {"format_version": FORMAT_VERSION} | meta
    payload = dict(arrays, meta=np.frombuffer(json.dumps(header).encode(), dtype=np.uint8))
    tmp = path.with_name(f".{path.name}.{os.getpid()}.tmp")
    try:
        with writing(path):
            path.parent.mkdir(parents=True, exist_ok=True)
            with open(tmp, "wb") as f:
                np.savez_compressed(f, **payload)
            os.replace(tmp, path)
    finally:
        tmp.unlink(missing_ok=True)


class _Refused(Exception):
    """Why a member cannot be read as it claims."""


def _read_member(archive: zipfile.ZipFile, name: str, archive_bytes: int, spec: Spec | None) -> np.ndarray:
    """Member `name`, once its .npy header (read alone) agrees with its size and, given, with `spec`."""
    info = archive.getinfo(f"{name}.npy")
    if info.compress_type not in (zipfile.ZIP_STORED, zipfile.ZIP_DEFLATED):
        raise _Refused("is compressed in a way clap never writes")
    largest = info.compress_size * (DEFLATE_RATIO if info.compress_type == zipfile.ZIP_DEFLATED else 1)
    if info.compress_size > archive_bytes or info.file_size > largest + 1024:
        raise _Refused(f"claims {info.file_size} bytes, more than its {info.compress_size} compressed bytes hold")
    with archive.open(info) as f:
        version = np.lib.format.read_magic(f)
        if version not in _HEADER_READERS:
            raise _Refused(f"has .npy format {version}, which clap never writes")
        shape, fortran, dtype = _HEADER_READERS[version](f)
        size = math.prod(shape) * dtype.itemsize
        if f.tell() + size != info.file_size:
            raise _Refused(f"claims shape {shape} of {dtype}, which is not the {info.file_size} bytes it holds")
        if spec is not None:
            dims, kinds = spec
            if dtype.kind not in kinds or dtype.fields is not None or dtype.itemsize > 8:
                raise _Refused(f"has dtype {dtype}, expected {' or '.join(_KIND_WORDS[k] for k in kinds)}")
            fits = [n == d if isinstance(d, int) else n in d for n, d in zip(shape, dims)]
            if len(shape) != len(dims) or not all(fits):
                raise _Refused(f"has shape {shape}, expected {_shape_words(dims)}")
        if dtype.hasobject:
            raise _Refused("holds Python objects, which loading would unpickle")
        array = np.empty(shape[::-1] if fortran else shape, dtype)
        buffer, read = memoryview(array.reshape(-1).view(np.uint8)), 0
        while read < size:
            got = f.readinto(buffer[read:])
            if not got:
                raise EOFError(f"member {name} ends before its data")
            read += got
        f.read(1)  # the end of the member, where zipfile checks its CRC
    return array.T if fortran else array


def _shape_words(dims) -> str:
    return "(" + ", ".join(str(d) if isinstance(d, int) else f"{d.start}..{d.stop - 1}" for d in dims) + ")"


def read_archive(path: Path, kind: str, select: Callable[[str], bool] | None = None,
                 specs: Callable[[str], Spec | None] | None = None, header=None) -> tuple[dict[str, np.ndarray], dict]:
    """The arrays whose names pass `select` (all by default: each is decompressed only when read) and the
    header; any damage is a CorruptDataError naming the file (`kind` says what it is). `specs(name)`: the
    layout a member must have (None: the archive holds no such member, and reading it is refused);
    `header`: the validator the JSON header must pass (`strict`: 5 is no text, "5" no number)."""
    from pydantic import ValidationError

    path = Path(path)
    if not path.exists():
        raise CorruptDataError(f"{kind} file {path} is missing")
    try:
        with zipfile.ZipFile(path) as archive:
            names = [n.removesuffix(".npy") for n in archive.namelist()]
            wanted = [n for n in names if n != "meta" and (select is None or select(n))]
            size = path.stat().st_size
            name = "meta"
            text = _read_member(archive, name, size, ((META_BYTES,), "u")).tobytes()
            meta = json.loads(text.decode())
            if not isinstance(meta, dict) or meta.get("format_version") != FORMAT_VERSION:
                version = meta.get("format_version") if isinstance(meta, dict) else None
                raise CorruptDataError(f"{kind} file {path} has format version {version}, "
                                       f"this clap reads version {FORMAT_VERSION}")
            if header is not None:
                meta = header.validate_json(text)
            arrays = {}
            for name in wanted:
                spec = specs(name) if specs is not None else None
                if spec is None and specs is not None:
                    raise _Refused(f"is not part of a {kind} file")
                arrays[name] = _read_member(archive, name, size, spec)
    except CorruptDataError:
        raise
    except _Refused as e:
        raise CorruptDataError(f"{kind} file {path} is damaged or forged: member {name} {e}") from None
    except ValidationError as e:
        first = e.errors()[0]
        field = ".".join(map(str, first["loc"]))
        raise CorruptDataError(f"{kind} file {path} is damaged or forged: header field {field} is "
                               f"{repr(first['input'])[:60]} ({first['msg'][0].lower()}{first['msg'][1:]})") from None
    except (zipfile.BadZipFile, EOFError, OSError, ValueError, KeyError, json.JSONDecodeError) as e:
        raise CorruptDataError(f"{kind} file {path} is corrupt or truncated ({type(e).__name__}: {e})") from None
    return arrays, meta
