import numpy as np
import pytest

from clap_core.data.collect import CollectConfig, collect
from clap_core.data.dataset import Dataset
from clap_core.errors import UsageError
from clap_core.data.object_scenes import record_object_scene
from clap_core.sim.cameras import CameraConfig
from clap_core.tasks.env import EnvConfig, TaskEnv


@pytest.fixture(scope="module")
def env():
    env = TaskEnv("pick_and_lift+0", EnvConfig(cameras=CameraConfig(48)))
    yield env
    env.close()


def test_scene_is_moved_rigidly_and_positions_are_the_objects(env):
    env.reset(5)
    before = {env.world.descriptions[n]: env.world.pose(b)[0] for n, b in env.world.scene_objects().items()}
    scene = record_object_scene(env, 5)
    assert set(scene.objects) == set(before)
    assert scene.transform["yaw"] != 0.0
    # a rigid planar motion keeps the distances between the objects
    names = sorted(n for n in before if n != "target")
    for a, b in zip(names, names[1:]):
        d_before = np.linalg.norm(before[a][:2] - before[b][:2])
        d_after = np.linalg.norm(np.subtract(scene.objects[a], scene.objects[b])[:2])
        assert abs(d_before - d_after) < 0.01
    # every recorded block is seen where it is said to be: its segmentation pixels in the front camera
    front = scene.cameras.index("front")
    body = env.world.bodies["block"]
    assert (scene.observation["object_id"][front] == body).any()


def test_same_seed_same_scene(env):
    a, b = record_object_scene(env, 9), record_object_scene(env, 9)
    assert a.objects == b.objects
    np.testing.assert_array_equal(a.observation["rgb"], b.observation["rgb"])


def test_collect_object_scenes_into_a_dataset_and_resume(tmp_path):
    config = CollectConfig(tasks=("stack_blocks+30", "push_button+0"), object_scenes=2, image_size=32)
    total, outcomes = collect(tmp_path, config)
    assert total == 4 and all(o.success for o in outcomes)
    scenes = list(Dataset(tmp_path).object_scenes())
    assert len(scenes) == 4 and all(s.observation["rgb"].shape == (4, 32, 32, 3) for s in scenes)
    assert Dataset(tmp_path).meta()["configs"]["object_scenes"]["object_scenes"] == 2
    assert collect(tmp_path, config)[0] == 0


def test_object_position_samples_point_at_the_objects(tmp_path):
    from clap_core.data.object_positions import ObjectPositionDataset
    from clap_core.geometry import ViewGeometry

    list(collect(tmp_path, CollectConfig(tasks=("pick_and_lift+0",), object_scenes=1, image_size=64))[1])
    sample = ObjectPositionDataset(tmp_path, ViewGeometry(resolution=96))[0]
    assert sample["object_pixels"].shape == (len(sample["object_names"]), 3, 2)
    top = 0  # the top view sees every block on the table: the block's pixel is drawn in its own colour
    for name, pixel, inside in zip(sample["object_names"], sample["object_pixels"], sample["object_inside"]):
        if name == "block" and inside:
            u, v = (int(round(float(c))) for c in pixel[top])
            red = sample["views_rgb"][top, :, v, u]
            assert red[0] > 0.6 and red[1] < 0.3 and red[2] < 0.3


def test_library_scenes_name_objects_in_training_pairings_only_and_show_no_task(tmp_path):
    from clap_core.tasks.object_library import LIBRARY_ID
    from clap_core.tasks.training_objects import held_out_pairs, pairs_of, training_pairs

    config = CollectConfig(library_scenes=3, seed=1000, image_size=32)
    total, outcomes = collect(tmp_path, config)
    assert total == 3 and all(o.success for o in outcomes)
    scenes = list(Dataset(tmp_path).object_scenes())
    assert {s.id for s in scenes} == {LIBRARY_ID} and all(2 <= len(s.objects) <= 5 for s in scenes)
    for scene in scenes:  # every name is a colour on an object as the training variations show it, never "olive cup"
        pairs = pairs_of(scene.objects)
        assert len(pairs) == len(scene.objects) and pairs <= training_pairs() and not pairs & held_out_pairs()
        assert all(0.7 < z < 0.9 for _, _, z in scene.objects.values())  # standing on the table
    assert collect(tmp_path, config)[0] == 0


def test_library_scenes_take_no_tasks():
    with pytest.raises(UsageError, match="library_scenes"):
        CollectConfig(library_scenes=2, tasks=("push_button+0",))


@pytest.mark.parametrize("change, message", [({"objects": None}, "header field objects is None"),
                                             ({"objects": {"block": [0.1, "0.2", 0.8]}}, "header field objects.block.1"),
                                             ({"seed": "5"}, "header field seed is '5'")])
def test_a_scene_file_with_a_forged_header_is_refused_naming_it(env, tmp_path, change, message):
    import json
    import re

    from clap_core.data.archive import FORMAT_VERSION
    from clap_core.data.object_scenes import read_object_scene, write_object_scene
    from clap_core.errors import CorruptDataError

    scene = record_object_scene(env, 3)
    path = tmp_path / "scene.npz"
    write_object_scene(path, scene)
    with np.load(path) as data:
        arrays = {k: data[k] for k in data.files}
    header = json.loads(bytes(arrays["meta"]).decode()) | change
    assert header["format_version"] == FORMAT_VERSION
    arrays["meta"] = np.frombuffer(json.dumps(header).encode(), dtype=np.uint8)
    np.savez_compressed(path, **arrays)
    with pytest.raises(CorruptDataError, match=re.escape(f"object scene file {path} is damaged or forged: {message}")):
        read_object_scene(path, with_observation=False)
