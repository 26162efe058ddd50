"""Where reset and expert-motion time goes, per task: a reset's wall and CPU time over seeds, split into PyBullet
IK (`Panda.inverse`), collision checks (`MotionPlanner.in_collision`) and the rest (loading, physics, Python),
then the expert's episode on that scene without rendering, split into planning (with its IK and collision
checks) and execution through the physics. The scene column fingerprints every seed's object poses and joint
angles, so that a speed-up can be seen to keep the same seed's scene.

    python bench/reset_profile.py [--tasks close_door+0,open_door+0] [--seeds 0-9] [--out FILE.md]
"""

from __future__ import annotations

import argparse
import hashlib
import os
import statistics
import sys
import time
from contextlib import ExitStack

import numpy as np
import pybullet as pb
from bench_sim import stopwatch
from rich.console import Console
from rich.table import Table

from clap_core.sim.cameras import CameraConfig
from clap_core.sim.motion import MotionPlanner
from clap_core.sim.robot import Panda
from clap_core.tasks.env import EnvConfig, TaskEnv
from clap_core.tasks.levels import L2, L3, L4, TRAIN

TIMED = ((Panda, "inverse"), (MotionPlanner, "in_collision"), (MotionPlanner, "plan"), (MotionPlanner, "execute"))


def first_of_each_task() -> list[str]:
    """Every task's first variation in the levels (train, L2, L3, L4 order)."""
    first = {}
    for variation in TRAIN + L2 + L3 + L4:
        first.setdefault(variation.split("+")[0], variation)
    return list(first.values())


def seed_range(text: str) -> list[int]:
    first, _, last = text.partition("-")
    return list(range(int(first), int(last or first) + 1))


def scene_state(env) -> np.ndarray:
    """Every scene object's base pose and joint angles, in name order."""
    world, values = env.world, []
    for name, body in sorted(env.world.scene_objects().items()):
        position, quaternion = world.pose(body)
        joints = [world.joint_position(body, j) for j in range(pb.getNumJoints(body, physicsClientId=world.client))]
        values += [*position, *quaternion, *joints]
    return np.array(values)


def profile_task(task: str, seeds: list[int], config: EnvConfig) -> dict:
    """Mean reset and episode times over the seeds, their split, the episodes solved and the scenes' fingerprint."""
    env = TaskEnv(task, config)
    reset_totals, episode_totals, walls, cpus, solved = {}, {}, [], [], 0
    fingerprint = hashlib.sha1()
    episode_wall = 0.0
    for seed in seeds:
        with ExitStack() as stack:
            for owner, method in TIMED:
                stack.enter_context(stopwatch(owner, method, reset_totals))
            wall, cpu = time.perf_counter(), time.process_time()
            env.reset(seed)
            walls.append(time.perf_counter() - wall)
            cpus.append(time.process_time() - cpu)
        fingerprint.update(np.round(scene_state(env), 9).tobytes())
        with ExitStack() as stack:
            for owner, method in TIMED:
                stack.enter_context(stopwatch(owner, method, episode_totals))
            start = time.perf_counter()
            solved += all(env.step(kf.action).ok for kf in env.task.expert(env)) and env.success()
            episode_wall += time.perf_counter() - start
    env.close()
    reset_wall = sum(walls)
    return {"reset_s": statistics.mean(walls), "reset_max_s": max(walls), "reset_cpu_s": statistics.mean(cpus),
            "reset_ik": reset_totals.get("inverse", 0.0) / reset_wall,
            "reset_collision": reset_totals.get("in_collision", 0.0) / reset_wall,
            "reset_ik_calls": reset_totals.get("inverse calls", 0) / len(seeds),
            "reset_collision_calls": reset_totals.get("in_collision calls", 0) / len(seeds),
            "episode_s": episode_wall / len(seeds),
            "episode_planning": episode_totals.get("plan", 0.0) / episode_wall,
            "episode_ik": episode_totals.get("inverse", 0.0) / episode_wall,
            "episode_execution": episode_totals.get("execute", 0.0) / episode_wall,
            "solved": solved, "scene": fingerprint.hexdigest()[:10]}


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--tasks", help="comma-separated variations (default: every task's first one)")
    parser.add_argument("--seeds", default="0-9", help="first-last, inclusive")
    parser.add_argument("--out", help="also write the table here (markdown code block)")
    args = parser.parse_args()
    seeds = seed_range(args.seeds)
    config = EnvConfig(cameras=CameraConfig(64))
    load = os.getloadavg()[0]
    table = Table(title=f"clap reset and expert motion, seeds {args.seeds}, {os.cpu_count()} cores")
    columns = ("task", "reset", "reset max", "reset cpu", "IK", "IK calls", "collision", "checks", "episode",
               "planning", "of it IK", "execution", "solved", "scene")
    for column in columns:
        table.add_column(column, justify="left" if column in ("task", "scene") else "right", no_wrap=True)
    for task in args.tasks.split(",") if args.tasks else first_of_each_task():
        r = profile_task(task, seeds, config)
        table.add_row(task, f"{r['reset_s']:.2f} s", f"{r['reset_max_s']:.2f} s", f"{r['reset_cpu_s']:.2f} s",
                      f"{r['reset_ik']:.0%}", f"{r['reset_ik_calls']:.0f}", f"{r['reset_collision']:.0%}",
                      f"{r['reset_collision_calls']:.0f}", f"{r['episode_s']:.2f} s",
                      f"{r['episode_planning']:.0%}", f"{r['episode_ik']:.0%}", f"{r['episode_execution']:.0%}",
                      f"{r['solved']}/{len(seeds)}", r["scene"])
    console = Console(width=200, record=bool(args.out))
    console.print(table)
    console.print("reset: mean wall time of env.reset(seed), max over the seeds, mean CPU time; IK and collision: "
                  "their share of the resets' wall time, their calls per reset (Panda.inverse, in_collision). episode: the expert's keyframes without rendering; planning "
                  "(with its IK) and execution (physics): shares of the episode's wall time. "
                  f"Load average {load:.1f} at the start, {os.getloadavg()[0]:.1f} at the end.")
    if args.out:
        with open(args.out, "w") as out:
            out.write(f"`{' '.join(['python', *sys.argv])}`\n\n```\n{console.export_text()}```\n")


if __name__ == "__main__":
    main()
