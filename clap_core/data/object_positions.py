"""Object-position samples for the planner: the canonical views of an object scene and, for every
object, its 3D position and its pixel in each view (the planner learns to name and point at objects)."""

from __future__ import annotations

from pathlib import Path

import torch

from ..geometry import ViewGeometry, fuse, project, render_views
from .dataset import Dataset
from .object_scenes import read_object_scene


class ObjectPositionDataset(torch.utils.data.Dataset):
    def __init__(self, root: Path | str, geometry: ViewGeometry = ViewGeometry()):
        self.dataset, self.geometry = Dataset(root), geometry
        self.rows = self.dataset.index("object_scenes")

    def __len__(self) -> int:
        return len(self.rows)

    def __getitem__(self, index: int) -> dict:
        scene = read_object_scene(self.dataset.root / self.rows[index]["file"])
        obs = scene.observation
        cloud = fuse(obs["rgb"], obs["depth"], obs["intrinsics"], obs["extrinsics"], self.geometry.bounds)
        views = render_views(cloud.points, cloud.colors, self.geometry)
        names = list(scene.objects)
        positions = torch.tensor([scene.objects[n] for n in names], dtype=torch.float32).reshape(-1, 3)
        pixels, inside = project(positions, self.geometry)
        return {"views_rgb": views.rgb, "views_mask": views.mask, "object_names": names,
                "object_positions": positions, "object_pixels": pixels, "object_inside": inside,
                "variation": scene.id, "seed": scene.seed}
