"""The run's validation (grammar decoding) on 200 held-out samples per kind: val200.py RUN DATA VAL"""
import dataclasses, json, sys, time
import torch
torch.set_num_threads(1)
from clap_core.planner import Planner, build_job
run, data, val = sys.argv[1:4]
planner = Planner.from_pretrained(run, device="cpu")
job = build_job(data, dataclasses.replace(planner.config, val_samples=200), val)
samples = list(job.val_dataset())
start = time.perf_counter()
m = job.validate(planner.model, [job.collate(samples[i:i + 8]) for i in range(0, len(samples), 8)])
keys = ("parsed", "plan_exact_match", "step_exact_match", "keypoint_cm_median", "keypoint_cm_p90", "keypoint_px_median",
        "keypoint_cm_step_right", "baseline_keypoint_cm", "object_cm_median", "object_cm_p90", "keypoint_cm_count")
print(json.dumps({k: round(m[k], 3) for k in keys} | {"seconds": round(time.perf_counter() - start)}))
