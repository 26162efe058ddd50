import numpy as np
import torch

from clap_core.geometry import PointCloud, compact, fuse, fuse_observation, pad_clouds, stack_frames, voxel_downsample
from clap_core.sim.cameras import fused_point_cloud
from clap_core.sim.world import SCENE_BOUNDS, TABLE_HEIGHT


def test_fusion_matches_the_simulators_unprojection_cropped_to_the_scene(cube_scene):
    frames, _, _, _ = cube_scene
    cloud = compact(fuse(**stack_frames(frames)))
    points, colors = fused_point_cloud(frames)
    inside = np.all((points >= SCENE_BOUNDS[0]) & (points <= SCENE_BOUNDS[1]), axis=1)
    assert len(cloud.points) == inside.sum() > 1000
    assert np.allclose(cloud.points.numpy(), points[inside], atol=1e-5)
    assert np.array_equal(cloud.colors.numpy(), colors[inside])


def test_fused_points_lie_on_the_table_and_the_cube_top(cube_scene):
    """Back-projection uses the renderer's own sampling point (the cameras' intrinsics carry it): the table's
    points at the table's height and the cube's top face at its height, to well under 0.1 mm."""
    frames, cube, lower, upper = cube_scene
    for name, frame in frames.items():
        points = fuse(**stack_frames({name: frame}), bounds=None).points.double().numpy()
        ids = frame.object_id.reshape(-1)
        table = points[(ids != cube) & (ids >= 0) & (np.abs(points[:, 2] - TABLE_HEIGHT) < 0.01)]
        assert len(table) > 1000 and np.median(np.abs(table[:, 2] - TABLE_HEIGHT)) < 2e-5, name
        top = points[(ids == cube) & (points[:, 2] > upper[2] - 0.005)]
        assert len(top) > 20 and np.median(np.abs(top[:, 2] - upper[2])) < 5e-5, name


def test_fusion_is_batched_over_observations(cube_scene):
    frames, _, _, _ = cube_scene
    arrays = stack_frames(frames)
    moved = dict(arrays, extrinsics=arrays["extrinsics"].copy())
    moved["extrinsics"][:, 2, 3] += 0.1  # the same images seen from 10 cm higher
    batch = fuse(**{k: np.stack([arrays[k], moved[k]]) for k in arrays}, bounds=None)
    for i, one in enumerate((arrays, moved)):
        single = fuse(**one, bounds=None)
        assert torch.allclose(batch.points[i], single.points, atol=1e-6, equal_nan=True)
        assert torch.equal(batch.colors[i], single.colors)
    assert torch.allclose(batch.points[1], batch.points[0] + torch.tensor([0, 0, 0.1]), atol=1e-5, equal_nan=True)


def test_a_stored_observation_fuses_with_its_other_fields_ignored(cube_scene):
    frames, _, _, _ = cube_scene
    stored = dict(stack_frames(frames), object_id=np.zeros((3, 128, 128), np.int32), gripper_open=True)
    cloud, reference = fuse_observation(stored), fuse(**stack_frames(frames))
    assert torch.equal(cloud.colors, reference.colors)
    assert torch.allclose(cloud.points, reference.points, equal_nan=True)


def test_padding_and_compacting_round_trip():
    a = PointCloud(torch.rand(5, 3), torch.randint(0, 256, (5, 3), dtype=torch.uint8))
    b = PointCloud(torch.rand(2, 3), torch.randint(0, 256, (2, 3), dtype=torch.uint8))
    batch = pad_clouds([a, b])
    assert batch.points.shape == (2, 5, 3)
    back = compact(PointCloud(batch.points[1], batch.colors[1]))
    assert torch.equal(back.points, b.points) and torch.equal(back.colors, b.colors)


def test_voxel_downsampling_averages_each_voxel(cube_scene):
    frames, _, _, _ = cube_scene
    cloud = compact(fuse(**stack_frames(frames)))
    down = voxel_downsample(cloud, voxel_size=0.02)
    assert 0 < len(down.points) < len(cloud.points) / 2
    # each output point is a voxel's mean: near input points, inside the input's extent
    nearest = torch.cdist(down.points, cloud.points).min(dim=1).values
    assert nearest.max() < 0.02 * np.sqrt(3)
    assert torch.all(down.points.min(dim=0).values >= cloud.points.min(dim=0).values - 1e-6)
    assert torch.all(down.points.max(dim=0).values <= cloud.points.max(dim=0).values + 1e-6)
    assert down.colors.dtype == torch.uint8
