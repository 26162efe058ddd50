"""Show what a collected episode holds: one PNG per keyframe with the four cameras side by side
(RGB above, depth below), and the keyframes' step instructions and task-related objects.

    clap collect data/ --tasks open_drawer --episodes-per-variation 1
    python examples/inspect_episode.py data/ --out keyframes/
"""

import argparse
from pathlib import Path

import imageio.v2 as imageio
import numpy as np

from clap_core.data.dataset import Dataset


def depth_to_gray(depth: np.ndarray) -> np.ndarray:
    near, far = np.percentile(depth, 1), np.percentile(depth, 99)
    gray = (np.clip((depth - near) / max(far - near, 1e-6), 0, 1) * 255).astype(np.uint8)
    return np.repeat(gray[..., None], 3, axis=-1)


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("dataset", type=Path)
    parser.add_argument("--episode", type=int, default=0, help="index in episodes.jsonl")
    parser.add_argument("--out", type=Path, default=Path("keyframes"))
    args = parser.parse_args()
    episode = list(Dataset(args.dataset).episodes())[args.episode]
    args.out.mkdir(parents=True, exist_ok=True)
    print(f"{episode.id} seed {episode.seed}: {episode.instruction!r}; cameras {', '.join(episode.cameras)}")
    for k, keyframe in enumerate(episode.keyframes):
        obs = episode.keyframe_observation(k)
        rgb = np.concatenate(list(obs["rgb"]), axis=1)
        depth = np.concatenate([depth_to_gray(d) for d in obs["depth"]], axis=1)
        path = args.out / f"{episode.id}_seed{episode.seed}_keyframe{k:02d}.png"
        imageio.imwrite(path, np.concatenate([rgb, depth], axis=0))
        objects = ", ".join(f"{name} at {np.round(pos, 3).tolist()}" for name, pos in keyframe.objects.items())
        print(f"  {k:2d} {keyframe.step!r} -> {np.round(keyframe.action.position, 3).tolist()} "
              f"open={keyframe.action.gripper_open}; {objects}; wrote {path}")


if __name__ == "__main__":
    main()
