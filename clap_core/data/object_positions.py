"""Object-position samples for the planner: the canonical views of an object scene and, for every
object, its 3D position and its pixel in each view (the planner learns to name and point at objects)."""

from __future__ import annotations

from pathlib import Path
from typing import Iterable

import torch

from ..config import config_dict
from ..geometry import ViewGeometry, fuse, project, render_views
from .dataset import Dataset
from .object_scenes import read_object_scene
from .view_cache import ViewCache, records_key


class ObjectPositionDataset(torch.utils.data.Dataset):
    """cache: a folder for a `ViewCache` of the rendered views (None: render every sample on the fly).
    files: only these scene files (paths as in the index); None: all."""

    def __init__(self, root: Path | str, geometry: ViewGeometry | None = None, cache: Path | str | None = None,
                 files: Iterable[str] | None = None):
        self.dataset, self.rows = Dataset.open(root, "object_scenes")
        self.layout = self.dataset.layout("object_scenes")
        self.geometry = geometry or ViewGeometry()
        if files is not None:
            chosen = set(files)
            self.rows = [row for row in self.rows if row["file"] in chosen]
        self.scenes = [read_object_scene(self.dataset.root / row["file"], False, self.layout) for row in self.rows]
        self.cache = None if cache is None else ViewCache(cache, {
            "samples": "object_positions", "geometry": config_dict(self.geometry),
            "records": records_key(self.dataset.root, self.rows)})

    def __len__(self) -> int:
        return len(self.rows)

    def __getitem__(self, index: int) -> dict:
        scene = self.scenes[index]
        views = self.cache.load(index, 0) if self.cache is not None else None
        if views is None:
            obs = read_object_scene(self.dataset.root / self.rows[index]["file"], layout=self.layout).observation
            cloud = fuse(obs["rgb"], obs["depth"], obs["intrinsics"], obs["extrinsics"], self.geometry.bounds)
            views = {"views": render_views(cloud.points, cloud.colors, self.geometry)}
            if self.cache is not None:
                self.cache.store(index, 0, views)
        names = list(scene.objects)
        positions = torch.tensor([scene.objects[n] for n in names], dtype=torch.float32).reshape(-1, 3)
        pixels, inside = project(positions, self.geometry)
        return {"views_rgb": views["views"].rgb, "views_mask": views["views"].mask, "object_names": names,
                "object_positions": positions, "object_pixels": pixels, "object_inside": inside,
                "variation": scene.id, "seed": scene.seed}
