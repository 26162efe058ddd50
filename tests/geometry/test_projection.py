import numpy as np
import pytest
import torch

from clap_core.geometry import (ViewGeometry, lift_heatmaps, lift_heatmaps_reference, point_from_pixels, project,
                               render_views)

GEOMETRY = ViewGeometry()


def test_a_known_point_projects_to_the_expected_pixels():
    # the centre of cell (10, 20, 30) of the 224^3 grid over the scene cube
    point = torch.tensor(GEOMETRY.lower + np.array([10.5, 20.5, 30.5]) * GEOMETRY.pixel_size)
    pixels, inside = project(point, GEOMETRY)
    assert bool(inside)
    expected = {  # (u, v); mirrored axes count from the far end: 223 - index
        "top": (20, 10),  # u = +y, v = +x
        "front": (20, 223 - 30),  # u = +y, v = -z
        "side": (223 - 10, 223 - 30),  # u = -x, v = -z
    }
    for name, uv in zip(GEOMETRY.view_names, pixels):
        assert uv.tolist() == pytest.approx(expected[name], abs=1e-9), name


def test_pixels_back_to_3d_within_half_a_pixel():
    rng = np.random.default_rng(0)
    points = torch.tensor(rng.uniform(GEOMETRY.lower, GEOMETRY.upper, size=(500, 3)))
    pixels, _ = project(points, GEOMETRY)
    back = point_from_pixels((pixels + 0.5).floor(), GEOMETRY)  # integer pixels, as a VLM answers
    assert torch.all((back - points).abs() <= torch.tensor(GEOMETRY.pixel_size) / 2 + 1e-12)
    assert torch.allclose(point_from_pixels(pixels, GEOMETRY), points)  # continuous pixels: exact


def test_pixels_back_to_3d_with_one_view_missing():
    point = torch.tensor([0.1, -0.2, 0.9], dtype=torch.float64)
    pixels, _ = project(point, GEOMETRY)
    pixels = pixels.clone()
    pixels[0] = torch.tensor([999.0, -5.0])  # top view answer garbage, marked invisible
    visible = torch.tensor([False, True, True])
    assert torch.allclose(point_from_pixels(pixels, GEOMETRY, visible), point)
    # with only the top view, z is unknown
    only_top = point_from_pixels(project(point, GEOMETRY)[0], GEOMETRY, torch.tensor([True, False, False]))
    assert torch.allclose(only_top[:2], point[:2]) and torch.isnan(only_top[2])


def test_a_view_that_cannot_tell_where_the_point_is_gives_way_to_the_views_that_can():
    point = torch.tensor([0.3, 0.1, 0.76], dtype=torch.float64)
    pixels, _ = project(point, GEOMETRY)
    wrong = pixels.clone()
    wrong[1, 0] += 20  # the front view's column (y) points at another target on the same row
    spread = torch.ones(3, 2, dtype=torch.float64)
    plain = point_from_pixels(wrong, GEOMETRY)
    assert abs(float(plain[1] - point[1])) > 5 * GEOMETRY.pixel_size[1]  # the mean takes half the miss
    assert torch.allclose(point_from_pixels(wrong, GEOMETRY, spread=spread), plain)  # equal spreads: the mean
    spread[1, 0] = 20.0  # the front view is unsure of its column
    weighted = point_from_pixels(wrong, GEOMETRY, spread=spread)
    assert float((weighted - point).abs().max()) < GEOMETRY.pixel_size[1] / 10
    batched = point_from_pixels(wrong.expand(4, 3, 2), GEOMETRY, spread=spread.expand(4, 3, 2))
    assert torch.allclose(batched, weighted.expand(4, 3))
    with pytest.raises(ValueError, match="positive"):
        point_from_pixels(wrong, GEOMETRY, spread=torch.zeros(3, 2))


def _heatmaps_peaked_at(points: torch.Tensor, geometry: ViewGeometry, sigma: float = 1.5) -> torch.Tensor:
    """Gaussian logits around each point's projection in each view: (B, V, R, R)."""
    pixels, _ = project(points, geometry)  # (B, V, 2)
    grid = torch.arange(geometry.resolution, dtype=points.dtype)
    du = (grid - pixels[..., 0, None]) ** 2  # (B, V, R) along u
    dv = (grid - pixels[..., 1, None]) ** 2
    return -(dv[..., :, None] + du[..., None, :]) / (2 * sigma ** 2) * 10


def test_lifting_returns_the_planted_maximum():
    rng = np.random.default_rng(1)
    points = torch.tensor(rng.uniform(GEOMETRY.lower, GEOMETRY.upper, size=(4, 3)), dtype=torch.float32)
    lifted, score = lift_heatmaps(_heatmaps_peaked_at(points, GEOMETRY), GEOMETRY)
    # the centre of the grid cell that holds the planted point
    assert torch.all((lifted - points).abs() <= torch.tensor(GEOMETRY.pixel_size, dtype=torch.float32) / 2 + 1e-5)
    assert torch.all(score > 0.1)


@pytest.mark.parametrize("bounds", [((-0.3, -0.5, 0.6), (0.7, 0.5, 1.6)), ((0.0, -0.2, 0.7), (0.4, 0.6, 1.0))])
def test_lifting_agrees_with_the_brute_force_grid_on_random_heatmaps(bounds):
    geometry = ViewGeometry(bounds=bounds, resolution=40)
    heatmaps = torch.randn(6, 3, 40, 40, generator=torch.Generator().manual_seed(2), dtype=torch.float64) * 3
    # a buffer of 7 x-slices, which does not divide R
    fast_point, fast_score = lift_heatmaps(heatmaps, geometry, buffer_elements=6 * 7 * 40 * 40)
    ref_point, ref_score = lift_heatmaps_reference(heatmaps, geometry, points_per_chunk=5000)
    assert torch.allclose(fast_point, ref_point)
    assert torch.allclose(fast_score, ref_score)


def test_lifting_batched_matches_unbatched():
    heatmaps = torch.randn(2, 3, 3, 64, 64, generator=torch.Generator().manual_seed(3))
    geometry = ViewGeometry(resolution=64)
    points, scores = lift_heatmaps(heatmaps, geometry)
    assert points.shape == (2, 3, 3) and scores.shape == (2, 3)
    for i in range(2):
        for j in range(3):
            point, score = lift_heatmaps(heatmaps[i, j], geometry)
            assert torch.equal(point, points[i, j]) and torch.equal(score, scores[i, j])


@pytest.mark.parametrize("shape, match", [
    ((3, 224), r"shaped \(\.\.\., 3, 224, 224\)"),  # too few dims
    ((2, 224, 224), r"got \(2, 224, 224\)"),  # views
    ((3, 112, 112), r"got \(3, 112, 112\)"),  # resolution of another geometry
    ((4, 3, 224, 200), r"got \(4, 3, 224, 200\)"),  # not square
])
def test_lifting_refuses_heatmaps_of_another_shape(shape, match):
    for lift in (lift_heatmaps, lift_heatmaps_reference):
        with pytest.raises(ValueError, match=match):
            lift(torch.zeros(shape), GEOMETRY)


@pytest.mark.parametrize("bad", [float("nan"), float("inf"), -float("inf")])
def test_lifting_refuses_non_finite_logits(bad):
    heatmaps = torch.zeros((2, 3, 224, 224))
    heatmaps[1, 2, 5, 7] = bad
    for lift in (lift_heatmaps, lift_heatmaps_reference):
        with pytest.raises(ValueError, match="NaN or infinite"):
            lift(heatmaps, GEOMETRY)
    with pytest.raises(ValueError, match="floating-point"):
        lift_heatmaps(torch.zeros((3, 224, 224), dtype=torch.long), GEOMETRY)


def test_a_flat_heatmap_returns_the_lower_corner_cell():
    point, score = lift_heatmaps(torch.full((3, 224, 224), 2.5), GEOMETRY)
    assert torch.allclose(point, torch.as_tensor(GEOMETRY.lower + GEOMETRY.pixel_size / 2, dtype=point.dtype))
    assert score.item() == pytest.approx(1 / 224 ** 2)


def test_a_point_on_an_upper_face_projects_to_an_existing_pixel():
    """The box is closed: points on its upper faces (and corner) land in the last pixel, where the renderer
    draws them; points outside still project off the image."""
    upper, lower = GEOMETRY.upper, GEOMETRY.lower
    on_faces = torch.tensor(np.array([upper, [upper[0], 0.0, 1.0], [0.2, upper[1], 1.0], [0.2, 0.0, upper[2]], lower]))
    for dtype in (torch.float32, torch.float64):
        pixels, inside = project(on_faces.to(dtype), GEOMETRY)
        index = (pixels + 0.5).floor()
        assert bool(inside.all()) and bool(((index >= 0) & (index <= 223)).all())
    views = render_views(on_faces[:1].float(), torch.full((1, 3), 255, dtype=torch.uint8), GEOMETRY, splat=1)
    pixels, _ = project(on_faces[0].float(), GEOMETRY)
    for v, (u, row) in enumerate((pixels + 0.5).floor().long().tolist()):
        assert views.mask[v, row, u]  # the renderer drew the corner at the same pixel
    outside, inside = project(torch.tensor(upper + 0.01), GEOMETRY)
    assert not bool(inside) and bool(((outside + 0.5).floor() > 223).any())
