"""An on-disk cache of rendered views for the training datasets, one compressed file per (sample, draw).

The entries live in a folder named by the hash of everything that decides them: the dataset's records
(file names, sizes, modification times), the sample config and this cache's format. A changed config or
a dataset that was collected further gets a new folder, so a stale entry is never read (old folders stay
until deleted, to be reused when a config comes back). Entries are written atomically, so several
DataLoader workers may fill one cache at once; the cache is derived data, so an unreadable entry is
recomputed and rewritten.

Views are stored exactly - rgb as the cloud's uint8 colours, xyz and depth as float32, the mask as bits -
so a sample read from the cache equals the one built on the fly bit for bit.
"""

from __future__ import annotations

import hashlib
import json
from pathlib import Path

import numpy as np
import torch

from ..errors import CorruptDataError
from ..geometry import Views
from .archive import read_archive, write_archive
from ..files import write_json_atomic

CACHE_VERSION = 2  # 2: augmented views move the whole cloud before cropping it
KIND = "view cache entry"


def records_key(root: Path, rows: list[dict]) -> list[list]:
    """What identifies a dataset's records: their order, names, sizes and modification times."""
    key = []
    for row in rows:
        stat = (Path(root) / row["file"]).stat()
        key.append([row["file"], stat.st_size, stat.st_mtime_ns])
    return key


class ViewCache:
    def __init__(self, parent: Path | str, key: dict):
        """`key`: JSON-able description of everything the cached views depend on (records and config)."""
        text = json.dumps({"cache_version": CACHE_VERSION} | key, sort_keys=True)
        self.folder = Path(parent) / f"views-{hashlib.sha256(text.encode()).hexdigest()[:16]}"
        self.folder.mkdir(parents=True, exist_ok=True)
        if not (self.folder / "key.json").exists():  # what the folder holds, for a person looking at it
            write_json_atomic(self.folder / "key.json", json.loads(text))

    def path(self, index: int, draw: int) -> Path:
        return self.folder / f"{index:07d}-{draw:03d}.npz"

    def load(self, index: int, draw: int) -> dict[str, Views | torch.Tensor] | None:
        """The entry stored for (index, draw), or None when there is none or it cannot be read."""
        path = self.path(index, draw)
        if not path.exists():
            return None
        try:
            arrays, meta = read_archive(path, KIND)
            entry: dict[str, Views | torch.Tensor] = {}
            for name in meta["views"]:
                depth = torch.from_numpy(arrays[f"{name}/depth"])
                mask = np.unpackbits(arrays[f"{name}/mask"], count=depth.numel()).astype(bool)
                entry[name] = Views(rgb=torch.from_numpy(arrays[f"{name}/rgb"]).float().div_(255),
                                    xyz=torch.from_numpy(arrays[f"{name}/xyz"]), depth=depth,
                                    mask=torch.from_numpy(mask).view(depth.shape))
            for name in meta["tensors"]:
                entry[name] = torch.from_numpy(arrays[name])
            return entry
        except (CorruptDataError, KeyError, ValueError, TypeError):
            return None

    def store(self, index: int, draw: int, entry: dict[str, Views | torch.Tensor]) -> None:
        """Views rendered from uint8 colours (as `fuse` returns them), and plain tensors."""
        arrays: dict[str, np.ndarray] = {}
        views = [name for name, value in entry.items() if isinstance(value, Views)]
        for name in views:
            v: Views = entry[name]
            arrays[f"{name}/rgb"] = v.rgb.mul(255).round_().to(torch.uint8).numpy()
            arrays[f"{name}/xyz"] = v.xyz.numpy()
            arrays[f"{name}/depth"] = v.depth.numpy()
            arrays[f"{name}/mask"] = np.packbits(v.mask.numpy().reshape(-1))
        tensors = [name for name in entry if name not in views]
        arrays |= {name: entry[name].numpy() for name in tensors}
        write_archive(self.path(index, draw), arrays, {"kind": KIND, "views": views, "tensors": tensors})
