"""Planner speed and size: the tiny model's training samples/s, generated tokens/s and seconds per planner
step on this CPU; for the paper's Qwen2.5-VL-3B-Instruct, total and LoRA-trainable parameters (counted on
the meta device from its published configuration) and the GPU memory one training step needs.

    python bench/bench_planner.py [--threads 1] [--data DIR] [--image-size 224] [--out bench/results/planner.txt]

Without --data, a small dataset is collected first (2 variations x 3 episodes, 128 px cameras, 5 follow-ups).
Training samples/s is measured on the cpu preset's settings (batch 8, AdamW), once with the views rendered on
the fly (the first pass over the data) and once read from the view cache (every later pass).
"""

from __future__ import annotations

import argparse
import os
import sys
import tempfile
import time
from pathlib import Path

from threads import pin_threads


def _args():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--threads", type=int, default=1)
    parser.add_argument("--data", type=Path, default=None)
    parser.add_argument("--image-size", type=int, default=224)
    parser.add_argument("--steps", type=int, default=15, help="optimiser steps timed per regime")
    parser.add_argument("--out", type=Path, default=None)
    return parser.parse_args()


ARGS = _args()
pin_threads(ARGS.threads)

import dataclasses  # noqa: E402

import numpy as np  # noqa: E402
import torch  # noqa: E402
from rich.console import Console  # noqa: E402
from rich.table import Table  # noqa: E402

from clap_core.data.collect import CollectConfig, collect  # noqa: E402
from clap_core.planner import build_job, resolve_planner_config  # noqa: E402
from clap_core.planner.model import add_lora, qwen25_vl_3b_config  # noqa: E402
from clap_core.planner.session import Planner  # noqa: E402

torch.set_num_threads(ARGS.threads)
GiB = 2 ** 30


def collect_data(root: Path) -> Path:
    tasks = ("push_button+0", "open_drawer+0")
    list(collect(root, CollectConfig(tasks=tasks, episodes_per_variation=3, image_size=128))[1])
    list(collect(root, CollectConfig(tasks=tasks, object_scenes=3, image_size=128))[1])
    return root


def time_training(job, source: str, steps: int, batch_size: int) -> tuple[float, float]:
    """(samples/s of whole optimiser steps on batches of one source - building the samples, encoding,
    forward, backward, AdamW -, milliseconds spent building a sample)."""
    data, model = job.train_dataset().sources[source][0], job.build_model()
    optimizer = torch.optim.AdamW(job.trainable_parameters(model), lr=1e-3)
    order = np.random.default_rng(0).permutation(len(data))
    order = np.tile(order, -(-steps * batch_size // len(order)))
    building = 0.0
    start = time.perf_counter()
    for s in range(steps):
        t = time.perf_counter()
        samples = [data[int(i)] for i in order[s * batch_size:(s + 1) * batch_size]]
        building += time.perf_counter() - t
        loss, _ = job.loss(model, job.collate(samples))
        loss.backward()
        torch.nn.utils.clip_grad_norm_(job.trainable_parameters(model), 1.0)
        optimizer.step()
        optimizer.zero_grad()
    return steps * batch_size / (time.perf_counter() - start), 1e3 * building / (steps * batch_size)


def time_generation(planner: Planner, conversation, tokens: int, repeat: int = 3) -> float:
    """Seconds to generate exactly `tokens` tokens (prefill included) for a conversation."""
    inputs = planner.encoder.prompt_inputs(conversation)
    best = float("inf")
    for _ in range(repeat):
        start = time.perf_counter()
        with torch.no_grad():
            planner.model.generate(**inputs, max_new_tokens=tokens, min_new_tokens=tokens, do_sample=False,
                                   pad_token_id=planner.encoder.pad_id)
        best = min(best, time.perf_counter() - start)
    return best


def paper_model_numbers(tokens_per_sample: float, patches_per_sample: int) -> list[tuple[str, str]]:
    """Qwen2.5-VL-3B-Instruct's configuration written out from its published config.json, instantiated on
    the meta device (no weights), LoRA added as the paper fine-tunes it."""
    from accelerate import init_empty_weights
    from transformers import Qwen2_5_VLForConditionalGeneration

    config = qwen25_vl_3b_config()
    with init_empty_weights():
        model = Qwen2_5_VLForConditionalGeneration(config)
    model.tie_weights()  # the input embedding doubles as the output layer (not tied inside the meta context)
    total = sum(p.numel() for p in model.parameters())
    vision_params = sum(p.numel() for n, p in model.named_parameters() if ".visual." in n and ".merger." not in n)
    merger = sum(p.numel() for n, p in model.named_parameters() if ".visual.merger." in n)
    model = add_lora(model, rank=8, alpha=32, vision="full")  # the numbers below were computed for vision full
    lora = sum(p.numel() for n, p in model.named_parameters() if "lora_" in n)
    trainable = sum(p.numel() for p in model.parameters() if p.requires_grad)
    h, inter, layers, vocab = 2048, 11008, 36, 151936
    vh, vinter, vdepth = 1280, 3420, 32
    # Activation memory per training sample under bf16 autocast over float32 weights, counted from the tensors
    # each layer keeps for the backward pass (flash/efficient attention: no s x s matrix): per token and layer
    # two RMSNorm inputs in float32 (2 x 4h), the bf16 inputs of the attention and MLP projections, q/k/v and the
    # attention output (about 8h x 2 B), and the four SwiGLU tensors of width `intermediate` (4 x 2 B each);
    # the same for each vision patch and block; the logits over the whole sequence (bf16, their float32 copy
    # and the float32 log-softmax: 10 B per vocabulary entry and token). With gradient checkpointing only each
    # layer's float32 input is kept, plus one layer's activations and the logits.
    per_token_layer = 2 * 4 * h + 8 * h * 2 + 4 * inter * 2
    per_patch_block = 2 * 4 * vh + 8 * vh * 2 + 4 * vinter * 2
    logits = 10 * vocab * tokens_per_sample
    full = tokens_per_sample * layers * per_token_layer + patches_per_sample * vdepth * per_patch_block + logits
    checkpointed = (tokens_per_sample * layers * 4 * h + patches_per_sample * vdepth * 4 * vh + logits
                    + tokens_per_sample * per_token_layer + patches_per_sample * per_patch_block)
    states = total * 4 + trainable * (4 + 8)  # float32 weights; float32 gradients and AdamW's two moments
    rows = [("paper model total parameters", f"{total / 1e9:.3f} B ({total:,})"),
            ("  vision tower without merger (trained)", f"{vision_params / 1e6:.1f} M"),
            ("  merger (frozen)", f"{merger / 1e6:.1f} M"),
            ("  LoRA r=8 adapters on the LLM (trained)", f"{lora / 1e6:.2f} M"),
            ("paper model trainable parameters", f"{trainable / 1e6:.1f} M ({trainable / total:.1%})"),
            ("weights + gradients + AdamW states", f"{states / GiB:.1f} GiB"),
            ("activations per sample (no checkpointing)", f"{full / GiB:.2f} GiB"),
            ("activations per sample (gradient checkpointing)", f"{checkpointed / GiB:.2f} GiB"),
            ("GPU memory at batch 64, no checkpointing", f"{(states + 64 * full) / GiB:.0f} GiB"),
            ("GPU memory at batch 64, gradient checkpointing", f"{(states + 64 * checkpointed) / GiB:.0f} GiB"),
            ("GPU memory at micro-batch 16 (x4 accumulation), checkpointing", f"{(states + 16 * checkpointed) / GiB:.0f} GiB")]
    return rows


def main() -> None:
    console = Console(record=True, width=110)
    threads_note = f"{ARGS.threads} thread(s); load average {os.getloadavg()[0]:.2f} on {os.cpu_count()} cores"
    with tempfile.TemporaryDirectory() as tmp:
        data = ARGS.data or collect_data(Path(tmp) / "data")
        base = resolve_planner_config("cpu")
        config = dataclasses.replace(base, image_size=ARGS.image_size, view_cache=False)
        job = build_job(data, config)
        batch = config.optim.batch_size
        rates = {"round 2 (views), rendered on the fly": time_training(job, "steps", ARGS.steps, batch)}
        cached_job = build_job(data, dataclasses.replace(config, view_cache=True))
        time_training(cached_job, "steps", ARGS.steps, batch)  # fills the cache for these samples (epoch 0's draw)
        rates["round 2 (views), views from the cache"] = time_training(cached_job, "steps", ARGS.steps, batch)
        rates["round 1 (text only)"] = time_training(job, "trajectory_plans", ARGS.steps, batch)
        rates["object positions, rendered on the fly"] = time_training(job, "object_positions", ARGS.steps, batch)

        counts = job.train_dataset().counts()
        steps_source = job.train_dataset().sources["steps"][0]
        step_conv = steps_source[0]
        plan_conv = job.train_dataset().sources["trajectory_plans"][0][0]
        encoder = job.encoder
        answer_tokens = {kind: float(np.mean([len(encoder.answer_ids(c.answer)) for c in convs]))
                         for kind, convs in (("step", [steps_source[i] for i in range(0, len(steps_source), 7)]),
                                             ("plan", [plan_conv]))}
        prompt_tokens = float(encoder.training_batch([step_conv])["input_ids"].shape[1])
        planner = Planner(job.build_model().eval(), job.processor, config)
        n = 128
        tokens_per_s = (n - 1) / (time_generation(planner, step_conv, n) - time_generation(planner, step_conv, 1))
        round2 = time_generation(planner, step_conv, round(answer_tokens["step"]))
        round1 = time_generation(planner, plan_conv, round(answer_tokens["plan"]))

    table = Table(title=f"planner benchmark (tiny model, {ARGS.image_size} px views, {threads_note})")
    table.add_column("measure")
    table.add_column("value", justify="right")
    rows = [("tiny model parameters", f"{sum(p.numel() for p in planner.model.parameters()) / 1e6:.2f} M"),
            ("epoch mixture of the benchmark data", ", ".join(f"{k} {v}" for k, v in counts.items()))]
    rows += [(f"training samples/s, batches of {name}", f"{rate:.1f}  (building a sample {build:.0f} ms)")
             for name, (rate, build) in rates.items()]
    slow, fast = rates["round 2 (views), rendered on the fly"][0], rates["round 2 (views), views from the cache"][0]
    rows += [(f"optimiser steps of batch {batch} in one hour, round 2 only", f"{3600 * slow / batch:.0f} (on the fly) .. "
              f"{3600 * fast / batch:.0f} (cached)"),
             ("round-2 sequence length (tokens)", f"{prompt_tokens:.0f} (answer {answer_tokens['step']:.0f})"),
             ("generated tokens/s (greedy, KV cache)", f"{tokens_per_s:.0f}"),
             ("seconds per planner step, round 2 only", f"{round2:.2f}"),
             ("seconds per planner step with round 1", f"{round1 + round2:.2f}  (round 1 {round1:.2f})")]
    patches = 3 * (224 // 14) ** 2
    tokens_paper = prompt_tokens - 3 * (ARGS.image_size // 28) ** 2 + 3 * (224 // 28) ** 2
    rows += paper_model_numbers(tokens_paper, patches)
    for row in rows:
        table.add_row(*row)
    console.print(table)
    console.print("Paper-model memory: float32 master weights (4 B/param), float32 gradients and AdamW moments for the "
                  "trainable ones (12 B/param), plus activations counted per layer from the tensors kept for the "
                  f"backward pass (see paper_model_numbers), for {tokens_paper:.0f} tokens (192 image tokens; text "
                  "counted with the tiny tokenizer, an upper bound for Qwen's) and 768 vision patches per sample. "
                  "Not measured: no GPU was available; expect +-30% (allocator slack, CUDA context ~1 GiB, temporaries).")
    if ARGS.out:
        ARGS.out.parent.mkdir(parents=True, exist_ok=True)
        ARGS.out.write_text(console.export_text())


if __name__ == "__main__":
    sys.exit(main())
