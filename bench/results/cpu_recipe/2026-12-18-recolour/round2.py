"""Round 2 of a planner given the true plan (round 1 skipped) on the first scenes of the cup variations: the step
and object names it writes, and how far its keypoint lies from the named cup and from the nearest other cup.
    python round2.py PLANNER_RUN [EPISODES]"""
import sys

import numpy as np

from clap_core.planner.session import Planner
from clap_core.sim.cameras import CameraConfig
from clap_core.tasks.env import EnvConfig, TaskEnv

planner = Planner.from_pretrained(sys.argv[1], device="cpu")
episodes = int(sys.argv[2]) if len(sys.argv) > 2 else 5
for variation in ("pick_up_cup+8", "pick_up_cup+10", "pick_up_cup+12", "pick_up_cup+13"):
    env = TaskEnv(variation, EnvConfig(cameras=CameraConfig(128)))
    near = []
    for e in range(episodes):
        env.reset(200_000 + e)
        session = planner.session(env.instruction)
        session.plan = [step for sub in env.task.plan().to_json() for step in sub][:3]
        out = session.step(env.observe())
        cup = np.asarray(env.world.pose("cup")[0])
        others = [np.asarray(env.world.pose(n)[0]) for n in env.task.cups[1:]]
        if out.keypoint is None:
            print(f"  {variation} {e}: no answer ({out.error})")
            continue
        kp = out.keypoint.numpy()
        to_cup = 100 * np.linalg.norm(kp[:2] - cup[:2])
        to_other = min(100 * np.linalg.norm(kp[:2] - o[:2]) for o in others)
        near.append(to_cup < to_other)
        others_named = [env.world.descriptions[n] for n in env.task.cups[1:]]
        print(f"  {variation} {e}: step {out.step!r}, objects {list(out.objects)}, keypoint {to_cup:.1f} cm from the cup "
              f"(xy), {to_other:.1f} cm from the nearest other; other cups {others_named}")
    print(f"{variation} {env.instruction!r}: keypoint nearer the named cup in {sum(near)} of {episodes}")
