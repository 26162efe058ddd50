import numpy as np
import pytest
import torch

from clap_core.geometry import ViewAxes, ViewGeometry, fuse, project, render_views, render_views_reference, stack_frames

GEOMETRY = ViewGeometry()


def _cube_label_views(cube_scene):
    """Render the scene with 'colour' 1 on the cube's points and 0 elsewhere, so the rgb channel says which
    pixels show the cube, independently of lighting."""
    frames, cube, _, _ = cube_scene
    cloud = fuse(**stack_frames(frames))
    on_cube = torch.as_tensor(np.concatenate([f.object_id.reshape(-1) == cube for f in frames.values()]))
    labels = on_cube[:, None].float().expand(-1, 3)
    return render_views(cloud.points, labels, GEOMETRY), cloud


def test_a_rendered_cube_appears_at_the_right_place_and_size(cube_scene):
    _, _, lower, upper = cube_scene
    views, _ = _cube_label_views(cube_scene)
    # the projections of the cube's box corners bound its silhouette in each view
    corners = torch.tensor(np.array(np.meshgrid(*zip(lower, upper), indexing="ij")).reshape(3, -1).T)
    corner_pixels, _ = project(corners, GEOMETRY)  # (8, V, 2)
    side_px = (upper - lower)[0] / GEOMETRY.pixel_size[0]  # 22.4 pixels
    for i, name in enumerate(GEOMETRY.view_names):
        v, u = np.nonzero(views.rgb[i, 0].numpy() > 0.5)
        assert len(u) > 0.6 * side_px ** 2, name
        # the silhouette's extent is the cube's, within the splat (1 px) and the cameras' edge pixels
        # (a 128 px camera pixel is about 2 view pixels here)
        for axis, found in ((0, u), (1, v)):
            expected_lo, expected_hi = corner_pixels[:, i, axis].min().item(), corner_pixels[:, i, axis].max().item()
            assert abs(found.min() - expected_lo) <= 3, (name, axis, found.min(), expected_lo)
            assert abs(found.max() - expected_hi) <= 3, (name, axis, found.max(), expected_hi)
    # the top view sees the cube's top face: depth from the top of the scene cube down to it
    top = views.rgb[0, 0] > 0.5
    assert views.depth[0][top].median().item() == pytest.approx(GEOMETRY.upper[2] - upper[2], abs=0.005)
    assert views.xyz[0, 2][top].median().item() == pytest.approx(upper[2], abs=0.005)


def test_fast_renderer_matches_the_plain_reference(cube_scene):
    frames, _, _, _ = cube_scene
    cloud = fuse(**stack_frames(frames))
    views = render_views(cloud.points, cloud.colors, GEOMETRY)
    ref = render_views_reference(cloud.points.numpy(), cloud.colors.numpy(), GEOMETRY)
    # identical but where float32 vs float64 puts a point on the other side of a pixel border
    assert (views.mask.numpy() == ref["mask"]).mean() > 0.999
    assert (np.abs(views.depth.numpy() - ref["depth"]) < 1e-5).mean() > 0.999
    assert (np.abs(views.rgb.numpy() - ref["rgb"]) < 1e-6).all(axis=1).mean() > 0.999
    assert (np.abs(views.xyz.numpy() - ref["xyz"]) < 1e-5).all(axis=1).mean() > 0.999


def test_the_nearest_point_wins_and_the_splat_fills_holes():
    geometry = ViewGeometry(bounds=((0, 0, 0), (1, 1, 1)), resolution=20,
                            views=(ViewAxes("top", u="+y", v="+x", depth="-z"),))
    # a sparse grid of points, one every other pixel, on a plane at z = 0.2, and one point above it
    cells = (np.arange(0, 20, 2) + 0.5) / 20
    x, y = np.meshgrid(cells, cells, indexing="ij")
    plane = np.stack([x.ravel(), y.ravel(), np.full(x.size, 0.2)], axis=1)
    points = torch.tensor(np.vstack([plane, [[cells[3], cells[4], 0.7]]]), dtype=torch.float32)
    colors = torch.zeros_like(points)
    colors[-1] = torch.tensor([1.0, 0.0, 0.0])
    sparse = render_views(points, colors, geometry, splat=1)
    splatted = render_views(points, colors, geometry, splat=3)
    assert sparse.mask.float().mean() == pytest.approx(0.25)  # holes between the samples
    assert splatted.mask[0, :19, :19].all()  # no holes (the last row/column have no neighbour beyond)
    # the high point is nearer the top viewer: it wins its own pixel and, splatted, its neighbours
    assert sparse.rgb[0, 0, 6, 8] == 1 and sparse.depth[0, 6, 8] == pytest.approx(0.3)
    assert torch.all(splatted.rgb[0, 0, 5:8, 7:10] == 1)
    assert splatted.rgb[0, 0].sum() == 9


def test_batched_rendering_matches_unbatched(cube_scene):
    frames, _, _, _ = cube_scene
    cloud = fuse(**stack_frames(frames))
    # a second cloud of a different size, NaN-padded to the first one's
    other = cloud.points[::3] + torch.tensor([0.05, -0.1, 0.0])
    padded = torch.full_like(cloud.points, torch.nan)
    padded[:len(other)] = other
    batch = render_views(torch.stack([cloud.points, padded]), torch.stack([cloud.colors, cloud.colors]), GEOMETRY)
    for i, points in enumerate((cloud.points, padded)):
        single = render_views(points, cloud.colors, GEOMETRY)
        for name in ("rgb", "xyz", "depth", "mask"):
            assert torch.equal(getattr(batch, name)[i], getattr(single, name)), name


def test_a_cloud_outside_the_box_renders_empty_views():
    points = torch.tensor([[5.0, 5.0, 5.0], [np.nan, 0.0, 1.0]])
    views = render_views(points, torch.ones_like(points), GEOMETRY)
    assert views.rgb.shape == (3, 3, 224, 224) and views.depth.shape == views.mask.shape == (3, 224, 224)
    assert not views.mask.any() and not views.rgb.any() and not views.depth.any()


def test_view_axes_are_validated():
    with pytest.raises(ValueError, match="each of x, y, z once"):
        ViewAxes("bad", u="+x", v="+x", depth="-z")
    with pytest.raises(ValueError, match="like"):
        ViewAxes("bad", u="x", v="+y", depth="-z")
