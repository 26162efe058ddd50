"""Does the pointer's readout limit its error? Teacher-forced pointer scores of a trained planner on held-out
samples, read out six ways: the softmax-weighted centre of the 3 x 3 patches round the best (the head's own),
the same at temperature 0.5 and 2, over 5 x 5 patches, over all patches, and a parabola fit of the
log-probabilities through the best patch and its neighbours (exact for a Gaussian-shaped score).

    python bench/results/planner_grounding/readout_variants.py RUN DATA VAL [--samples 100]
"""

import argparse
import dataclasses

import numpy as np
import torch

from clap_core.planner import Planner, build_job
from clap_core.planner.pointer import PointScores

MODEL_INPUTS = ("input_ids", "attention_mask", "mm_token_type_ids", "pixel_values", "image_grid_thw")
QUERIES = ("pointer_rows", "pointer_tokens", "pointer_images")


def windowed(head, logits, h, w, radius: int, temperature: float = 1.0) -> torch.Tensor:
    centres = head.centres(h, w, logits)
    best = centres[logits.argmax(-1)]
    near = ((centres[None, None] - best[:, :, None]).abs() <= head.patch_size * (radius + 0.01)).all(-1)
    return torch.softmax((logits / temperature).masked_fill(~near, float("-inf")), -1) @ centres


def parabola(head, logits, h, w) -> torch.Tensor:
    log_p = torch.log_softmax(logits, -1)
    best = logits.argmax(-1)
    r, c = best // w, best % w

    def at(rr, cc):
        return torch.gather(log_p, 2, (rr.clamp(0, h - 1) * w + cc.clamp(0, w - 1))[..., None])[..., 0]

    def offset(before, centre, after, inside):
        curvature = before - 2 * centre + after
        o = 0.5 * (before - after) / torch.where(curvature < -1e-6, curvature, torch.full_like(curvature, -1e6))
        return torch.where(inside, o.clamp(-0.5, 0.5), torch.zeros_like(o))

    centre = at(r, c)
    dc = offset(at(r, c - 1), centre, at(r, c + 1), (c > 0) & (c < w - 1))
    dr = offset(at(r - 1, c), centre, at(r + 1, c), (r > 0) & (r < h - 1))
    p = head.patch_size
    return torch.stack([(c + dc) * p + (p - 1) / 2, (r + dr) * p + (p - 1) / 2], -1)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("run")
    parser.add_argument("data")
    parser.add_argument("val")
    parser.add_argument("--samples", type=int, default=100)
    args = parser.parse_args()
    planner = Planner.from_pretrained(args.run, device="cpu")
    job = build_job(args.data, dataclasses.replace(planner.config, val_samples=args.samples), args.val)
    model, head = planner.model, planner.model.head
    readouts = {"3x3 (the head's)": lambda lg, h, w: head.readout(PointScores(lg), h, w).pixels,
                "3x3, temperature 0.5": lambda lg, h, w: windowed(head, lg, h, w, 1, 0.5),
                "3x3, temperature 2": lambda lg, h, w: windowed(head, lg, h, w, 1, 2.0),
                "5x5": lambda lg, h, w: windowed(head, lg, h, w, 2),
                "all patches": lambda lg, h, w: torch.softmax(lg, -1) @ head.centres(h, w, lg),
                "parabola fit": lambda lg, h, w: parabola(head, lg, h, w)}
    samples = [c for c in job.val_dataset() if c.images is not None]
    errors: dict[tuple[str, str], list[float]] = {}
    for i in range(0, len(samples), 8):
        convs = samples[i:i + 8]
        batch = job.collate(convs)
        with torch.no_grad():
            scores, _, (h, w) = model.point_scores(*(batch[k] for k in QUERIES), **{k: batch[k] for k in MODEL_INPUTS})
        logits = scores.logits
        rows = batch["pointer_rows"].tolist()
        # a step answer's last point value is its keypoint; every other one is an object's
        kinds = ["keypoint" if convs[r].kind == "step" and (j + 1 == len(rows) or rows[j + 1] != r) else "object"
                 for j, r in enumerate(rows)]
        for name, readout in readouts.items():
            error = torch.linalg.norm(readout(logits.float(), h, w) - batch["pointer_targets"].float(), dim=-1).mean(-1)
            for kind, e in zip(kinds, error.tolist()):
                errors.setdefault((kind, name), []).append(e)
    print(f"{'point':9s} {'readout':22s} {'n':>4s} {'mean':>6s} {'median':>6s} {'p90':>6s}  (px, mean over the 3 views)")
    for (kind, name), values in errors.items():
        print(f"{kind:9s} {name:22s} {len(values):4d} {np.mean(values):6.2f} {np.median(values):6.2f} "
              f"{np.percentile(values, 90):6.2f}")


if __name__ == "__main__":
    main()
