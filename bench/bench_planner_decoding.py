"""A trained planner under each decoding: the validation metrics on N held-out samples of each kind (parse
rate, plan and step exact match, keypoint and object errors beside the mean-keypoint baseline), the seconds
and model forward passes a planner step costs, and, for scale, rendering the observation the step reads.
Grammar decoding is timed with and without its prompt-lookup drafts (greedy answers are the same either
way: tests/planner/test_decoding.py), so its validation is run once.

    python bench/bench_planner_decoding.py RUN DATA VAL [--samples 200] [--threads 1] [--out FILE.txt]

RUN is a `clap finetune-planner` run folder, DATA the data it trained on (its training episodes give the
baseline), VAL the held-out data (GemBench's validation seed). The step timing replays `--steps` keyframes
of VAL's episodes through `PlannerSession.step` (round 1 where the session plans, then round 2).
"""

from __future__ import annotations

import argparse
import dataclasses
import os
import sys
import time
from pathlib import Path

from threads import pin_threads


def _args():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("run", type=Path)
    parser.add_argument("data", type=Path)
    parser.add_argument("val", type=Path)
    parser.add_argument("--samples", type=int, default=200, help="held-out samples per kind")
    parser.add_argument("--steps", type=int, default=40, help="keyframes replayed for the step timing")
    parser.add_argument("--threads", type=int, default=1)
    parser.add_argument("--camera-size", type=int, default=128, help="camera resolution of the rendering reference")
    parser.add_argument("--out", type=Path, default=None)
    return parser.parse_args()


ARGS = _args()
pin_threads(ARGS.threads)

import numpy as np  # noqa: E402
import torch  # noqa: E402
from rich.console import Console  # noqa: E402
from rich.table import Table  # noqa: E402

from clap_core.data.trajectories import TrajectoryConfig, TrajectoryDataset  # noqa: E402
from clap_core.geometry import Views  # noqa: E402
from clap_core.planner import Planner, build_job  # noqa: E402
from clap_core.planner.decoding import DRAFT_TOKENS  # noqa: E402
from clap_core.sim.cameras import CameraConfig  # noqa: E402
from clap_core.tasks.env import EnvConfig, TaskEnv  # noqa: E402

torch.set_num_threads(ARGS.threads)

METRICS = ("parsed", "plan_exact_match", "step_exact_match", "keypoint_cm_median", "keypoint_cm_p90",
           "keypoint_cm_views_mean_median", "keypoint_cm_views_mean_p90",
           "keypoint_px_median", "keypoint_px_p90", "keypoint_cm_step_right", "baseline_keypoint_cm",
           "baseline_keypoint_model_step_cm", "keypoint_text_cm", "object_cm_median", "object_cm_p90",
           "object_cm_views_mean_median", "object_cm_views_mean_p90",
           "object_px_median", "image_loss", "image_loss_shuffled_views", "parsed_count", "keypoint_cm_count",
           "object_cm_count")


def validation(planner: Planner, decoding: str) -> tuple[dict[str, float], float]:
    """The training job's validation on ARGS.samples samples per kind, and its seconds per answer."""
    config = dataclasses.replace(planner.config, val_samples=ARGS.samples, decoding=decoding)
    job = build_job(ARGS.data, config, ARGS.val)
    samples = list(job.val_dataset())
    batches = [job.collate(samples[i:i + 8]) for i in range(0, len(samples), 8)]
    start = time.perf_counter()
    metrics = job.validate(planner.model, batches)
    return metrics, (time.perf_counter() - start) / len(samples)


def step_timing(planner: Planner) -> tuple[float, float, float]:
    """Mean seconds, chosen tokens and model forwards per `PlannerSession.step` over replayed keyframes."""
    geometry = planner.geometry
    trajectories = TrajectoryDataset(ARGS.val, TrajectoryConfig(followups=0, augment=None, centre_noise=0.0,
                                                                geometry=geometry, zoom_views=False))
    seconds, tokens, forwards = [], [], []
    for file, episode in trajectories.episodes.items():
        session = planner.session(episode.instruction)
        for index in [i for i, ref in enumerate(trajectories.refs) if ref.file == file]:
            sample = trajectories[index]
            out = session.step(Views(*(sample[f"views_{n}"] for n in ("rgb", "xyz", "depth", "mask"))))
            seconds.append(out.seconds)
            tokens.append(out.generated_tokens)
            forwards.append(out.forwards)
        if len(seconds) >= ARGS.steps:
            break
    return float(np.mean(seconds)), float(np.mean(tokens)), float(np.mean(forwards))


def observation_seconds(repeat: int = 5) -> float:
    env = TaskEnv("push_button+0", EnvConfig(cameras=CameraConfig(ARGS.camera_size)))
    env.reset(0)
    start = time.perf_counter()
    for _ in range(repeat):
        env.observe()
    seconds = (time.perf_counter() - start) / repeat
    env.close()
    return seconds


# column -> (decoding, prompt-lookup draft tokens, whether to run the validation)
VARIANTS = {"grammar": ("grammar", DRAFT_TOKENS, True), "grammar, no drafts": ("grammar", 0, False),
            "free": ("free", DRAFT_TOKENS, True)}


def main() -> None:
    console = Console(record=True, width=120)
    rows = {}
    for column, (decoding, drafts, validate) in VARIANTS.items():
        planner = Planner.from_pretrained(ARGS.run, device="cpu", decoding=decoding)
        planner.decoder.draft_tokens = drafts
        if validate:
            metrics, per_answer = validation(planner, decoding)
            rows[column] = metrics | {"seconds per answer (validation)": per_answer}
        seconds, tokens, forwards = step_timing(planner)
        rows[column] = rows.get(column, {}) | {"seconds per planner step": seconds, "chosen tokens per step": tokens,
                                               "model forwards per step": forwards}
    render = observation_seconds()
    note = f"{ARGS.threads} thread(s); load average {os.getloadavg()[0]:.2f} on {os.cpu_count()} cores"
    table = Table(title=f"planner decoding: {ARGS.run} on {ARGS.val} ({note})")
    table.add_column("measure")
    for column in VARIANTS:
        table.add_column(column, justify="right")
    names = [m for m in METRICS if any(m in r for r in rows.values())] + [
        "seconds per answer (validation)", "seconds per planner step", "chosen tokens per step", "model forwards per step"]
    for name in names:
        table.add_row(name, *(f"{rows[c][name]:.3f}" if name in rows[c] else "-" for c in VARIANTS))
    table.add_row(f"seconds to render an observation (4 cameras, {ARGS.camera_size} px)", f"{render:.3f}", "", "")
    console.print(table)
    per_object = sorted(k for k in rows["grammar"] if k.startswith("object_cm/"))
    if per_object:
        console.print("object error per name, grammar (cm): " + ", ".join(
            f"{k.split('/', 1)[1]} {rows['grammar'][k]:.1f}" for k in per_object))
    if ARGS.out:
        ARGS.out.parent.mkdir(parents=True, exist_ok=True)
        ARGS.out.write_text(console.export_text())


if __name__ == "__main__":
    sys.exit(main())
