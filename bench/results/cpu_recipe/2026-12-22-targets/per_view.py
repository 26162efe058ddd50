"""Where the planner's 3D error comes from: for every object its answers locate on the held-out samples (and
every step keypoint), the pixel error in each view, the pointer's spread in each view, the 3D error along
each world axis from each view that sees the axis, from the two views' plain mean, and from the mean
weighed by the pointer's spread (what the session lifts since this pass).

    python per_view.py RUN DATA VAL [--samples 200] [--threads 2] > per_view.txt

The views are axis-aligned (CANONICAL_VIEWS): top sees x and y, front y and z, side x and z.
"""

from __future__ import annotations

import argparse
import dataclasses
from collections import defaultdict

import numpy as np
import torch

from clap_core.geometry import point_from_pixels
from clap_core.planner import Planner, build_job, prompts
from clap_core.planner.decoding import Decoder

AXES = "xyz"


def main() -> None:
    parser = argparse.ArgumentParser()
    parser.add_argument("run")
    parser.add_argument("data")
    parser.add_argument("val")
    parser.add_argument("--samples", type=int, default=200)
    parser.add_argument("--threads", type=int, default=2)
    args = parser.parse_args()
    torch.set_num_threads(args.threads)
    planner = Planner.from_pretrained(args.run, device="cpu")
    config = dataclasses.replace(planner.config, val_samples=args.samples)
    job = build_job(args.data, config, args.val)
    geometry = planner.geometry
    decoder = Decoder.for_config(planner.model, job.encoder, config)
    names = geometry.view_names
    visible = torch.eye(len(names), dtype=torch.bool)  # one view at a time
    # group -> rows: per-view px error (V,), mean spread (V,), per-axis cm error of each single view (V, 3),
    # of the plain mean (3,) and of the spread-weighed mean (3,)
    rows: dict[str, list] = defaultdict(list)

    def add(group: str, predicted, truth, spread: torch.Tensor) -> None:
        predicted, truth = torch.as_tensor(predicted).double(), torch.as_tensor(truth).double()
        px = torch.linalg.norm(predicted - truth, dim=-1)
        point = point_from_pixels(truth, geometry)
        single = point_from_pixels(predicted.expand(len(names), -1, -1), geometry, visible) - point
        plain = point_from_pixels(predicted, geometry) - point
        weighed = point_from_pixels(predicted, geometry, spread=spread) - point
        rows[group].append((px.numpy(), spread.double().mean(-1).numpy(), 100 * single.abs().numpy(),
                            100 * plain.abs().numpy(), 100 * weighed.abs().numpy()))

    for conv in job.val_dataset():
        if conv.kind == "plan":
            continue
        try:
            answer = decoder.answer(conv)
            text, spreads = answer.text, answer.spread_by_key()
            parsed = (prompts.parse_objects(text, config.image_size) if conv.kind == "objects"
                      else prompts.parse_round2(text, config.image_size, config.prompt_options))
        except prompts.PlannerOutputError:
            continue
        objects = parsed if conv.kind == "objects" else parsed.objects
        for name, truth in conv.target["objects"].items():
            if name in objects:
                kind = "target" if name.endswith("target") else name.split()[-1]
                add(f"{conv.kind} answers: {kind}", objects[name], truth, spreads[name])
        if conv.kind == "step":
            add(f"keypoint: {conv.target['step']}", parsed.keypoint_pixels, conv.target["keypoint_pixels"],
                spreads["keypoint"])

    seen = [(a, i) for a in range(3) for i, v in enumerate(names) if _sees(geometry, v, AXES[a])]
    header = (["group", "n"] + [f"{v} px" for v in names] + [f"{v} spread px" for v in names]
              + [f"{AXES[a]} cm ({names[i]})" for a, i in seen] + [f"{a} cm mean" for a in AXES]
              + [f"{a} cm weighed" for a in AXES] + ["3D cm mean", "3D cm weighed"])
    print("medians over the group's answers; a view's axis estimate uses that view alone; spread: the mean of the "
          "pointer's u and v deviations")
    print("\t".join(header))
    for group in sorted(rows, key=lambda g: (g.split(":")[0], -len(rows[g]))):
        px, spread, single, plain, weighed = (np.median([r[k] for r in rows[group]], axis=0) for k in range(5))
        norms = [np.median([np.linalg.norm(r[k]) for r in rows[group]]) for k in (3, 4)]
        cells = [group, str(len(rows[group]))] + [f"{p:.1f}" for p in (*px, *spread)]
        cells += [f"{single[i, a]:.1f}" for a, i in seen] + [f"{f:.1f}" for f in (*plain, *weighed, *norms)]
        print("\t".join(cells))


def _sees(geometry, view: str, axis: str) -> bool:
    """Whether the view's image plane holds the world axis (not its depth)."""
    u, v, _ = next(g for g in geometry.views if g.name == view).parsed()
    return AXES.index(axis) in (u[0], v[0])


if __name__ == "__main__":
    main()
