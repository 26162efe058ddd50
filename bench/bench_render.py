"""Rendering: an observation's cost (the four cameras) with PyBullet's TinyRenderer and its EGL plugin at 128 and
256 px, what segmentation masks add to an image, the two renderers' pixels compared on the same scene, and where
an expert episode's recording time goes (its keyframe observations, its follow-up observations, the rest).

    python bench/bench_render.py [--task open_drawer+0] [--repeats 7] [--episodes 2] [--out bench/results/render.md]

Renderers are timed in turn, one observation each per round, so that a load that changes during the run weighs
on both alike; wall time waits for a core, CPU time (the process's, the EGL rasteriser's threads included) less.
"""

from __future__ import annotations

import argparse
import os
import platform
import statistics
import sys
import time
from importlib.metadata import version

import numpy as np
import pybullet as pb
from bench_sim import stopwatch

from clap_core.data.recording import RecordingConfig, record_expert_episode
from clap_core.sim.cameras import FAR, NEAR, PYBULLET_RENDERERS, STATIC_CAMERAS, CameraConfig, unproject
from clap_core.sim.world import RENDERERS, TABLE_HEIGHT
from clap_core.tasks.env import EnvConfig, TaskEnv

SIZES = (128, 256)


def timed(fn) -> tuple[float, float]:
    wall, cpu = time.perf_counter(), time.process_time()
    fn()
    return time.perf_counter() - wall, time.process_time() - cpu


def image(env: TaskEnv, camera: str, flags: int):
    """One camera's raw getCameraImage, with the segmentation flags given (Cameras.render asks for ids)."""
    pose, size = env.cameras.extrinsics(camera), env.config.cameras.image_size
    eye = pose[:3, 3]
    view = pb.computeViewMatrix(eye, eye + pose[:3, 2], -pose[:3, 1])
    projection = pb.computeProjectionMatrixFOV(STATIC_CAMERAS[camera].fov_deg, 1.0, NEAR, FAR)
    pb.getCameraImage(size, size, view, projection, renderer=PYBULLET_RENDERERS[env.world.renderer], flags=flags,
                      physicsClientId=env.world.client)


def observation_costs(task: str, repeats: int) -> list[str]:
    kinds = {"observation": lambda env: env.observe(),
             "front image, ids": lambda env: image(env, "front", pb.ER_SEGMENTATION_MASK_OBJECT_AND_LINKINDEX),
             "front image, no ids": lambda env: image(env, "front", pb.ER_NO_SEGMENTATION_MASK)}
    lines = ["| renderer | px | observation (4 cameras) wall | its CPU | front image with ids | without ids |",
             "| --- | --- | --- | --- | --- | --- |"]
    for size in SIZES:  # one EGL client at a time: a process's clients share the newest one's context
        envs, times = {}, {}
        for renderer in RENDERERS:
            env = envs[renderer] = TaskEnv(task, EnvConfig(cameras=CameraConfig(size), renderer=renderer))
            env.reset(0)
            env.observe()  # the first images set the renderer up
        for _ in range(repeats):
            for renderer, env in envs.items():
                for kind, fn in kinds.items():
                    times.setdefault((renderer, kind), []).append(timed(lambda: fn(env)))
        for renderer, env in envs.items():
            median = {kind: [statistics.median(t[i] for t in times[renderer, kind]) * 1e3 for i in (0, 1)]
                      for kind in kinds}
            lines.append(f"| {renderer} | {size} | {median['observation'][0]:.0f} ms | {median['observation'][1]:.0f} ms "
                         f"| {median['front image, ids'][0]:.0f} ms | {median['front image, no ids'][0]:.0f} ms |")
            env.close()
    return lines


def pixel_differences(task: str) -> list[str]:
    """Per camera, both renderers' observation of the same scene (seed 0): RGB, the share of pixels whose body
    differs (edges, and what the two rasterise differently), depth where both saw the same body (which the
    renderers' sampling points, a fraction of a pixel apart, make differ on slanted surfaces), and how far each
    renderer's unprojected table points lie from the table's height (EGL: its 16-bit depth buffer)."""
    lines = ["| px | camera | mean abs RGB difference (0-255) | pixels > 32 apart | other body | depth, same body: "
             "median abs | p95 | table points off its height, median: tiny | egl |",
             "| --- | --- | --- | --- | --- | --- | --- | --- | --- |"]
    for size in SIZES:
        frames = {}
        for renderer in RENDERERS:
            env = TaskEnv(task, EnvConfig(cameras=CameraConfig(size), renderer=renderer))
            env.reset(0)
            frames[renderer], table = env.observe().frames, env.world.bodies["table"]
            env.close()
        for camera in CameraConfig().names:
            tiny, egl = frames["tiny"][camera], frames["egl"][camera]
            rgb = np.abs(tiny.rgb.astype(int) - egl.rgb.astype(int))
            same = tiny.object_id == egl.object_id
            depth = np.abs(tiny.depth - egl.depth)[same & (tiny.depth < FAR - 0.01)] * 1e3
            off_table = [table_height_error(frames[renderer][camera], table) for renderer in RENDERERS]
            lines.append(f"| {size} | {camera} | {rgb.mean():.1f} | {np.mean(rgb.max(-1) > 32):.1%} | "
                         f"{1 - same.mean():.1%} | {np.median(depth):.2f} mm | {np.percentile(depth, 95):.1f} mm | "
                         + " | ".join(f"{e:.3f} mm" for e in off_table) + " |")
    return lines


def table_height_error(frame, table: int) -> float:
    """Median distance (mm) of the frame's unprojected table points from the table's top."""
    points, _ = unproject(frame)
    seen = frame.object_id.reshape(-1)[frame.depth.reshape(-1) < FAR - 0.01] == table
    return float(np.median(np.abs(points[seen, 2] - TABLE_HEIGHT)) * 1e3)


def recording_split(task: str, episodes: int) -> list[str]:
    """An expert episode's recording (collect's job, the file not written) split into the reset (scene and the
    expert's check), the keyframe observations, the follow-up observations (rendered during the motions) and the
    rest (planning and physics), at 256 px, the collection default."""
    lines = ["| renderer | episode (mean) | reset | keyframe observations | follow-up observations | rest | "
             "observations per episode (keyframes + follow-ups) |", "| --- | --- | --- | --- | --- | --- | --- |"]
    for renderer in RENDERERS:
        env = TaskEnv(task, EnvConfig(cameras=CameraConfig(256), renderer=renderer))
        totals, counts = {}, [0, 0]
        moving = False
        original_observe, original_step = env.observe, env.step

        def observe(render=True):
            start = time.perf_counter()
            try:
                return original_observe(render)
            finally:
                kind = "follow-ups" if moving else "keyframes"
                totals[kind] = totals.get(kind, 0.0) + time.perf_counter() - start
                counts[moving] += 1

        def step(action):
            nonlocal moving
            moving = True
            try:
                return original_step(action)
            finally:
                moving = False

        env.observe, env.step = observe, step
        start = time.perf_counter()
        with stopwatch(TaskEnv, "reset", totals):
            kept = sum(record_expert_episode(env, seed, RecordingConfig())[0] is not None for seed in range(episodes))
        wall = time.perf_counter() - start
        env.close()
        rest = wall - totals["reset"] - totals["keyframes"] - totals["follow-ups"]
        lines.append(f"| {renderer} | {wall / episodes:.2f} s ({kept}/{episodes} kept) | {totals['reset'] / wall:.0%} | "
                     f"{totals['keyframes'] / wall:.0%} | **{totals['follow-ups'] / wall:.0%}** | {rest / wall:.0%} | "
                     f"{counts[0] / episodes:.1f} + {counts[1] / episodes:.1f} |")
    return lines


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--task", default="open_drawer+0")
    parser.add_argument("--repeats", type=int, default=7, help="timed observations per renderer and size")
    parser.add_argument("--episodes", type=int, default=2, help="expert episodes recorded per renderer")
    parser.add_argument("--out", help="also write the tables to this markdown file")
    args = parser.parse_args()
    load = os.getloadavg()[0]
    report = [f"# Rendering: TinyRenderer against EGL ({args.task})", "",
              "    python " + " ".join(sys.argv), "",
              f"{os.cpu_count()} cores ({platform.machine()}), load average {load:.1f} at the start, pybullet "
              f"{version('pybullet')}", "",
              f"## An observation's cost (median of {args.repeats})", "", *observation_costs(args.task, args.repeats),
              "", "## The two renderers' pixels on the same scene (seed 0)", "", *pixel_differences(args.task), "",
              f"## Where an expert episode's recording goes ({args.episodes} episodes, 256 px)", "",
              *recording_split(args.task, args.episodes), ""]
    text = "\n".join(report)
    print(text)
    if args.out:
        with open(args.out, "w") as f:
            f.write(text)


if __name__ == "__main__":
    main()
