"""How robust the overfit test (tests/planner/test_training.py::test_overfit_planner_replays_its_training_episodes_
step_by_step) is to the model's initialisation and the thread count: the same job and replay, for each
PlannerConfig seed, with and without the pointer's offsets, the worst keypoint pixel error over the replayed
keyframes (the test allows 3 px) and whether every step was right.

    python bench/results/planner_grounding/overfit_robustness.py [--seeds 0 1 2 3] [--threads 1 2] [--steps 400]
        [--offsets both|on|off]
"""

from __future__ import annotations

import argparse
import sys
import tempfile
import time
from pathlib import Path

import torch

from clap_core.data.collect import CollectConfig, collect
from clap_core.data.trajectories import TrajectoryConfig, TrajectoryDataset
from clap_core.geometry import ViewGeometry, Views
from clap_core.planner import Planner, PlannerConfig, build_job
from clap_core.training import OptimConfig, train

IMAGE_SIZE = 56  # the planner tests' view size
TWO_TASKS = ("push_button+0", "open_drawer+0")  # the tests' dataset (tests/conftest.py)


def replay(run: Path, data: Path, files) -> tuple[float, bool]:
    """The worst keypoint error (px, any view and axis) and whether every step and plan was right."""
    planner = Planner.from_pretrained(run, device="cpu")
    trajectories = TrajectoryDataset(data, TrajectoryConfig(followups=0, augment=None, centre_noise=0.0,
                                                            geometry=ViewGeometry(resolution=IMAGE_SIZE),
                                                            zoom_views=False), files=files)
    worst, right = 0.0, True
    for file, episode in trajectories.episodes.items():
        session = planner.session(episode.instruction)
        for k, index in enumerate(i for i, ref in enumerate(trajectories.refs) if ref.file == file):
            sample = trajectories[index]
            out = session.step(Views(*(sample[f"views_{n}"] for n in ("rgb", "xyz", "depth", "mask"))))
            if out.error is not None:
                return float("inf"), False
            right &= out.step == episode.keyframes[k].step and out.plan == episode.plan[0]
            worst = max(worst, float((out.keypoint_pixels - sample["keypoint_pixels"]).abs().max()))
    return worst, right


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seeds", type=int, nargs="+", default=[0, 1, 2, 3])
    parser.add_argument("--threads", type=int, nargs="+", default=[1])
    parser.add_argument("--steps", type=int, default=400)
    parser.add_argument("--offsets", choices=["both", "on", "off"], default="both", help="the pointer's offsets")
    args = parser.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        data = Path(tmp) / "data"
        list(collect(data, CollectConfig(tasks=TWO_TASKS, episodes_per_variation=2, image_size=64,
                                         followup_observations=2))[1])
        list(collect(data, CollectConfig(tasks=TWO_TASKS, object_scenes=2, image_size=64))[1])
        print(f"{'threads':>7s} {'seed':>4s} {'offsets':>7s} {'steps':>5s} {'worst px':>8s} {'steps right':>11s} "
              f"{'seconds':>7s}", flush=True)
        for threads in args.threads:
            torch.set_num_threads(threads)
            for seed in args.seeds:
                for offsets in {"both": (False, True), "on": (True,), "off": (False,)}[args.offsets]:
                    config = PlannerConfig(image_size=IMAGE_SIZE, pointer_head=True, pointer_offsets=offsets,
                                           language_plans=False, object_positions=False, augment=False,
                                           view_cache=False, followups=0, val_fraction=0.25, val_samples=2,
                                           max_new_tokens=200, seed=seed)
                    job = build_job(data, config)
                    run = Path(tmp) / f"run-{threads}-{seed}-{offsets}"
                    start = time.perf_counter()
                    train(job, run, OptimConfig(lr=3e-3, batch_size=7, steps=args.steps, epochs=None, log_every=50,
                                                seed=0))
                    worst, right = replay(run, data, job.files["episodes"][0])
                    print(f"{threads:7d} {seed:4d} {str(offsets):>7s} {args.steps:5d} {worst:8.2f} {str(right):>11s} "
                          f"{time.perf_counter() - start:7.0f}", flush=True)


if __name__ == "__main__":
    sys.exit(main())
