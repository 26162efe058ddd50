"""Perception geometry: fused point clouds, three canonical orthographic views, pixel <-> 3D, heatmap
lifting, crop-and-zoom and SE(3) augmentation. Conventions are in `views`' docstring."""

from .augment import AugmentConfig, RigidTransform, augment_sample, random_transform
from .pointcloud import PointCloud, compact, fuse, pad_clouds, stack_frames, voxel_downsample
from .projection import lift_heatmaps, lift_heatmaps_reference, point_from_pixels, project
from .views import CANONICAL_VIEWS, ViewAxes, ViewGeometry, Views, render_views, render_views_reference
from .zoom import CropZoom

__all__ = [
    "AugmentConfig", "RigidTransform", "augment_sample", "random_transform",
    "PointCloud", "compact", "fuse", "pad_clouds", "stack_frames", "voxel_downsample",
    "lift_heatmaps", "lift_heatmaps_reference", "point_from_pixels", "project",
    "CANONICAL_VIEWS", "ViewAxes", "ViewGeometry", "Views", "render_views", "render_views_reference",
    "CropZoom",
]
