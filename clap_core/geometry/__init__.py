"""Perception geometry: fused point clouds, three canonical orthographic views, pixel <-> 3D, heatmap
lifting, crop-and-zoom and SE(3) augmentation. Conventions are in `views`' docstring.

    cloud = fuse_observation(episode.keyframe_observation(k))  # world frame, NaN where dropped
    views = render_views(cloud.points, cloud.colors)            # rgb/xyz (3, 3, 224, 224), depth/mask (3, 224, 224)
    pixels, inside = project(keypoint)                          # (3, 2): (u, v) in top, front, side
    zoom = CropZoom.around(keypoint)                            # zoom x4 around the keypoint
    fine = zoom.render(cloud.points, cloud.colors)              # the zoomed views
    point, score = lift_heatmaps(logits)                        # (..., 3, 224, 224) -> (..., 3)
    world_point = zoom.invert(point)
"""

from .augment import AugmentConfig, RigidTransform, random_transform
from .pointcloud import (PointCloud, compact, fuse, fuse_observation, pad_clouds, stack_frames, to_open3d,
                         voxel_downsample)
from .projection import lift_heatmaps, lift_heatmaps_reference, point_from_pixels, project
from .views import CANONICAL_VIEWS, ViewAxes, ViewGeometry, Views, render_views, render_views_reference
from .zoom import CropZoom

__all__ = [
    "AugmentConfig", "RigidTransform", "random_transform",
    "PointCloud", "compact", "fuse", "fuse_observation", "pad_clouds", "stack_frames", "to_open3d", "voxel_downsample",
    "lift_heatmaps", "lift_heatmaps_reference", "point_from_pixels", "project",
    "CANONICAL_VIEWS", "ViewAxes", "ViewGeometry", "Views", "render_views", "render_views_reference",
    "CropZoom",
]
