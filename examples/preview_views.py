"""Preview the perception geometry: one observation's three canonical views (RGB), with the target keypoint
(the next keyframe's action position) and the task-related objects drawn where they project, above the
zoomed views around the keypoint. A person can check at a glance that the geometry is right.

    python examples/preview_views.py --task pick_and_lift+0 --out /tmp/preview.png   # live, expert's first keyframe
    python examples/preview_views.py --dataset data/ --episode 0 --keyframe 1 --out preview.png
"""

from __future__ import annotations

import argparse
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
import torch  # noqa: E402

from clap_core.data.dataset import Dataset  # noqa: E402
from clap_core.geometry import (CropZoom, ViewGeometry, Views, fuse_observation, project, render_views,  # noqa: E402
                                stack_frames)
from clap_core.sim.cameras import CameraConfig  # noqa: E402
from clap_core.tasks.base import Keyframe  # noqa: E402
from clap_core.tasks.env import EnvConfig, TaskEnv  # noqa: E402


def live_observation(task: str, seed: int, image_size: int) -> tuple[dict[str, np.ndarray], Keyframe, str]:
    env = TaskEnv(task, EnvConfig(cameras=CameraConfig(image_size)))
    env.reset(seed)
    observation = stack_frames(env.cameras.render_all())
    keyframe = next(env.task.expert(env))  # planned from the scene just observed
    title = f"{task} seed {seed}: {env.instruction!r}"
    env.close()
    return observation, keyframe, title


def stored_observation(root: Path, episode: int, k: int) -> tuple[dict[str, np.ndarray], Keyframe, str]:
    stored = list(Dataset(root).episodes())[episode]
    title = f"{stored.id} seed {stored.seed}: {stored.instruction!r}"
    return stored.keyframe_observation(k), stored.keyframes[k], title


def draw_row(axes, views: Views, geometry: ViewGeometry, keypoint: np.ndarray, objects: dict[str, np.ndarray]):
    """One view per axis, with the keypoint (a star) and the objects (labelled circles) where they project."""
    for i, (ax, name) in enumerate(zip(axes, geometry.view_names)):
        ax.imshow(views.rgb[i].permute(1, 2, 0).numpy())
        ax.set_title(name)
        ax.set_xticks([])
        ax.set_yticks([])
        for label, point in objects.items():
            pixels, inside = project(torch.as_tensor(point, dtype=torch.float64), geometry)
            if inside:
                u, v = pixels[i].tolist()
                ax.plot(u, v, marker="o", markersize=7, markerfacecolor="none", markeredgecolor="cyan", mew=2)
                ax.annotate(label, (u, v), xytext=(5, -5), textcoords="offset points", color="white", fontsize=7,
                            bbox={"facecolor": "black", "alpha": 0.5, "pad": 1, "linewidth": 0})
        pixels, inside = project(torch.as_tensor(keypoint, dtype=torch.float64), geometry)
        if inside:
            ax.plot(*pixels[i].tolist(), marker="*", markersize=16, color="yellow", markeredgecolor="black")


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--task", default="pick_and_lift+0")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--image-size", type=int, default=256)
    parser.add_argument("--dataset", type=Path, help="read a collected episode instead of a live scene")
    parser.add_argument("--episode", type=int, default=0, help="index in the dataset's episodes.jsonl")
    parser.add_argument("--keyframe", type=int, default=0)
    parser.add_argument("--zoom", type=float, default=4.0)
    parser.add_argument("--out", type=Path, default=Path("preview.png"))
    args = parser.parse_args()

    if args.dataset:
        observation, keyframe, title = stored_observation(args.dataset, args.episode, args.keyframe)
    else:
        observation, keyframe, title = live_observation(args.task, args.seed, args.image_size)
    geometry = ViewGeometry()
    cloud = fuse_observation(observation, bounds=None)
    keypoint = np.asarray(keyframe.action.position)
    zoom = CropZoom.around(keypoint, geometry, args.zoom)
    objects = {name: np.asarray(p) for name, p in keyframe.objects.items()}

    fig, axes = plt.subplots(2, 3, figsize=(12, 8.4))
    draw_row(axes[0], render_views(cloud.points, cloud.colors, geometry), geometry, keypoint, objects)
    draw_row(axes[1], zoom.render(cloud.points, cloud.colors, geometry), geometry, zoom.apply(keypoint),
             {name: zoom.apply(p) for name, p in objects.items()})
    axes[1, 0].set_ylabel(f"zoom x{args.zoom:g} around the keypoint")
    fig.suptitle(f"{title}\nstep {keyframe.step!r}, keypoint (star) {np.round(keypoint, 3).tolist()} "
                 f"(gripper {'open' if keyframe.action.gripper_open else 'closed'})", fontsize=10)
    fig.tight_layout()
    args.out.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(args.out, dpi=100)
    print(f"wrote {args.out}")


if __name__ == "__main__":
    main()
