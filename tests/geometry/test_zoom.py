import numpy as np
import torch

from clap_core.geometry import CropZoom, ViewGeometry, lift_heatmaps, project
from clap_core.sim.action import Action

GEOMETRY = ViewGeometry()


def test_zoom_then_inverse_is_the_identity():
    rng = np.random.default_rng(0)
    points = torch.tensor(rng.uniform(GEOMETRY.lower, GEOMETRY.upper, size=(100, 3)))
    zoom = CropZoom.around(torch.tensor([0.2, 0.1, 0.9]), GEOMETRY, zoom=4)
    assert torch.allclose(zoom.invert(zoom.apply(points)), points)
    action = Action((0.25, 0.05, 0.85), (0.0, 1.0, 0.0, 0.0), gripper_open=False)
    back = zoom.invert_action(zoom.apply_action(action))
    assert np.allclose(back.position, action.position) and back.quaternion == action.quaternion


def test_zoom_recentres_on_the_keypoint_and_scales_distances():
    keypoint = np.array([0.2, 0.1, 0.9])
    zoom = CropZoom.around(keypoint, GEOMETRY, zoom=4)
    assert np.allclose(zoom.apply(keypoint), GEOMETRY.centre)
    offset = np.array([0.01, -0.02, 0.03])
    assert np.allclose(zoom.apply(keypoint + offset) - GEOMETRY.centre, 4 * offset)


def test_zoomed_views_show_the_keypoints_neighbourhood_magnified():
    keypoint = torch.tensor([0.2, 0.1, 0.9])
    zoom = CropZoom.around(keypoint, GEOMETRY, zoom=4)
    # a 1 cm cube of points around a point 5 cm from the keypoint, and a far point that is cropped away
    rng = np.random.default_rng(1)
    near = torch.tensor([0.25, 0.1, 0.9]) + torch.tensor(rng.uniform(-0.005, 0.005, (2000, 3)), dtype=torch.float32)
    points = torch.cat([near, torch.tensor([[0.6, -0.4, 1.5]])])
    views = zoom.render(points, torch.ones_like(points), GEOMETRY, splat=1)
    assert views.mask.sum(dim=(1, 2)).min() > 0
    # in the top view the blob sits 5 cm * 4 = 0.2 m (44.8 px) below the centre row, 1 cm * 4 (9 px) wide
    v, u = torch.nonzero(views.mask[0], as_tuple=True)
    assert abs(v.float().mean().item() - (111.5 + 0.05 * 4 * 224)) < 1.0
    assert abs(u.float().mean().item() - 111.5) < 1.0
    assert 8 <= (u.max() - u.min()).item() + 1 <= 10
    # the far point left the zoomed box
    assert zoom.apply(points[-1:]).abs().max() > GEOMETRY.upper.max()


def test_a_point_lifted_in_the_zoomed_views_maps_back_to_the_world():
    keypoint = torch.tensor([0.2, 0.1, 0.9], dtype=torch.float64)
    target = torch.tensor([0.21, 0.095, 0.93], dtype=torch.float64)
    zoom = CropZoom.around(keypoint, GEOMETRY, zoom=4)
    pixels, _ = project(zoom.apply(target), GEOMETRY)
    grid = torch.arange(GEOMETRY.resolution, dtype=torch.float64)
    rows, columns = grid[None, :, None], grid[None, None, :]
    heatmaps = -((rows - pixels[:, 1, None, None]) ** 2 + (columns - pixels[:, 0, None, None]) ** 2)
    lifted, _ = lift_heatmaps(heatmaps, GEOMETRY)
    # the fine grid: about 1.1 mm per cell
    assert torch.all((zoom.invert(lifted) - target).abs() <= torch.tensor(GEOMETRY.pixel_size) / 4 / 2 + 1e-9)


def test_batched_zoom_uses_one_centre_per_sample():
    centres = torch.tensor([[0.2, 0.1, 0.9], [0.0, -0.2, 1.0]])
    zoom = CropZoom.around(centres[:, None], GEOMETRY, zoom=4)  # (B, 1, 3) against clouds (B, N, 3)
    clouds = torch.rand(2, 10, 3)
    zoomed = zoom.apply(clouds)
    for i in range(2):
        assert torch.allclose(zoomed[i], CropZoom.around(centres[i], GEOMETRY, zoom=4).apply(clouds[i]))
