import json

import numpy as np
import open3d as o3d
import torch
from typer.testing import CliRunner

from clap_cli.main import app
from clap_core.geometry import fuse_observation, stack_frames
from clap_core.sim.cameras import CameraConfig
from clap_core.tasks.env import EnvConfig, TaskEnv


def test_rollout_saves_each_steps_cloud_and_keypoint_as_ply(tmp_path):
    out = tmp_path / "clouds"
    result = CliRunner().invoke(app, ["rollout", "--task", "push_button+0", "--seed", "1", "--image-size", "32",
                                      "--save-clouds", str(out)])
    assert result.exit_code == 0, result.output
    steps = [json.loads(line) for line in (out / "steps.jsonl").read_text().splitlines()]
    assert f"in {len(steps)} steps" in result.output and len(steps) >= 2
    # what the first step saw: the same scene, fused as the pipeline fuses it
    env = TaskEnv("push_button+0", EnvConfig(cameras=CameraConfig(32)))
    env.reset(1)
    cloud = fuse_observation(stack_frames(env.observe().frames))
    first_action = next(env.task.expert(env)).action
    env.close()
    kept = ~torch.isnan(cloud.points).any(dim=1)

    read = o3d.io.read_point_cloud(str(out / steps[0]["cloud"]))
    assert len(read.points) == steps[0]["points"] == int(kept.sum()) > 1000
    np.testing.assert_allclose(np.asarray(read.points), cloud.points[kept].numpy(), atol=1e-6)
    np.testing.assert_array_equal(np.round(np.asarray(read.colors) * 255), cloud.colors[kept].numpy())
    marker = o3d.io.read_triangle_mesh(str(out / steps[0]["keypoint_mesh"]))
    assert len(marker.triangles) > 0 and np.allclose(np.asarray(marker.vertex_colors), (1, 0, 0))
    # the expert has no keypoint of its own: its action's position stands for it
    np.testing.assert_allclose(np.asarray(marker.vertices).mean(axis=0), first_action.position, atol=1e-6)
    np.testing.assert_allclose(steps[0]["keypoint"], first_action.position, atol=1e-5)
    assert all((out / s["cloud"]).is_file() and (out / s["keypoint_mesh"]).is_file() for s in steps)
