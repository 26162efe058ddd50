"""Seconds per CLAP policy step on the CPU, its parts apart: rendering the observation, fusing the cloud, the
planner (rendering its views, round 1 when a sub-task begins, round 2 every step) and the actor (zoomed
views, forward, lifting the heatmaps), against the cost of rendering the observation itself.

    python bench/bench_policy.py --planner runs/cpu-recipe/planner --actor runs/cpu-recipe/actor \
        --task push_button+0 --image-size 128 --steps 12 [--threads 1]
"""

from __future__ import annotations

import argparse
import os
import time


def main():
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--planner", required=True)
    parser.add_argument("--actor", required=True)
    parser.add_argument("--task", default="push_button+0")
    parser.add_argument("--image-size", type=int, default=128)
    parser.add_argument("--steps", type=int, default=12, help="policy steps timed (over several episodes)")
    parser.add_argument("--threads", type=int, default=1)
    parser.add_argument("--out", default=None, help="also write the table to this text file")
    args = parser.parse_args()
    os.environ.setdefault("OMP_NUM_THREADS", str(args.threads))

    import numpy as np
    import torch
    from rich.console import Console
    from rich.table import Table

    from clap_core.geometry import render_views
    from clap_core.policy.clap import gripper_pose, observation_cloud
    from clap_core.policy.registry import make_policy
    from clap_core.sim.cameras import CameraConfig
    from clap_core.tasks.env import EnvConfig, TaskEnv

    torch.set_num_threads(args.threads)
    policy = make_policy("clap", planner=args.planner, actor=args.actor)
    env = TaskEnv(args.task, EnvConfig(cameras=CameraConfig(args.image_size)))
    parts = {k: [] for k in ("render observation", "fuse cloud", "planner views", "planner (rounds 1 + 2)",
                             "actor (zoom + forward + lift)")}
    rounds, tokens = [], []
    seed = 0
    while len(parts["actor (zoom + forward + lift)"]) < args.steps:
        env.reset(seed)
        seed += 1
        session = policy.planner.session(env.instruction)
        for _ in range(4):
            start = time.perf_counter()
            observation = env.observe()
            parts["render observation"].append(time.perf_counter() - start)
            start = time.perf_counter()
            cloud = observation_cloud(observation)
            parts["fuse cloud"].append(time.perf_counter() - start)
            start = time.perf_counter()
            views = render_views(cloud.points, cloud.colors, policy.planner.geometry)
            parts["planner views"].append(time.perf_counter() - start)
            start = time.perf_counter()
            planned = session.step(views)
            parts["planner (rounds 1 + 2)"].append(time.perf_counter() - start)
            rounds.append(planned.planned)
            tokens.append(planned.generated_tokens)
            keypoint = planned.keypoint if planned.error is None else torch.as_tensor(env.robot.grasp_pose()[0])
            start = time.perf_counter()
            with torch.no_grad():
                action = policy.actor.predict(cloud.points, cloud.colors, np.asarray(keypoint, dtype=np.float32),
                                              planned.step or env.instruction, gripper_pose(observation),
                                              observation.gripper_open).action
            parts["actor (zoom + forward + lift)"].append(time.perf_counter() - start)
            if not env.step(action).ok or env.success():
                break
    env.close()
    table = Table(title=f"CLAP policy step, cpu preset, {args.task}, {args.image_size} px cameras, "
                        f"{args.threads} thread(s), load {os.getloadavg()[0]:.1f} on {os.cpu_count()} cores")
    for column in ("part", "mean s", "median s", "steps"):
        table.add_column(column, justify="left" if column == "part" else "right")
    model = ("planner views", "planner (rounds 1 + 2)", "actor (zoom + forward + lift)")
    for name, times in parts.items():
        table.add_row(name, f"{np.mean(times):.3f}", f"{np.median(times):.3f}", str(len(times)))
    policy_step = [sum(parts[k][i] for k in model + ("fuse cloud",)) for i in range(len(parts["fuse cloud"]))]
    table.add_row("[bold]policy step (fuse + planner + actor)", f"{np.mean(policy_step):.3f}",
                  f"{np.median(policy_step):.3f}", str(len(policy_step)))
    console = Console(record=True, width=110)
    console.print(table)
    console.print(f"round 1 ran on {sum(rounds)} of {len(rounds)} steps; {np.mean(tokens):.0f} generated tokens "
                  f"a step; the observation itself (rendering) costs {np.mean(parts['render observation']):.3f} s")
    if args.out:
        with open(args.out, "w") as f:
            f.write(console.export_text())


if __name__ == "__main__":
    main()
