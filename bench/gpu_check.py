"""The paper presets on one GPU, measured: training steps of the paper planner (Qwen2.5-VL-3B's architecture,
random weights: the hub is out of reach, LoRA r=8 alpha=32 on the vision tower's and the LLM's linear layers,
bf16 autocast, micro-batch 16, gradient checkpointing), of the paper actor (SigLIP base + DINOv2 base, frozen,
RVT-2's transformer) and of RVT-2 (CLIP-text base), each with peak GPU memory and samples/s; EGL rendering of
an observation; a CLAP policy step on the GPU (tiny planner and actor trained one step).

    bash bench/gpu_check.sh            # on a GPU machine: writes bench/results/gpu.txt (a few minutes)
    bash bench/gpu_check.sh --tiny     # on the CPU with tiny sizes (what the test suite runs)

The encoders' architectures are their published configurations (google/siglip-base-patch16-224,
facebook/dinov2-base, openai/clip-vit-base-patch32's text model) with the project's byte tokenizer (258 tokens)
in place of their vocabularies; the planner's sequences come from the project's tokenizer (Qwen's is not
reachable here: an upper bound on Qwen's lengths). A training step reuses one prepared batch, so samples/s is
the model's, data loading apart.
"""

from __future__ import annotations

import argparse
import dataclasses
import os
import sys
import tempfile
import time
from pathlib import Path


def _args():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--tiny", action="store_true", help="tiny sizes on the CPU (checks the script, measures nothing)")
    parser.add_argument("--steps", type=int, default=3, help="timed training steps per model (after one warm-up)")
    parser.add_argument("--out", type=Path, default=None, help="default bench/results/gpu.txt (--tiny: print only)")
    args = parser.parse_args()
    if args.steps < 1:
        parser.error("--steps must be at least 1")
    return args


ARGS = _args()
if ARGS.tiny:
    os.environ.setdefault("OMP_NUM_THREADS", "1")

import torch  # noqa: E402

from clap_core.actor.encoders import byte_tokenizer  # noqa: E402
from clap_core.actor.training import build_job as actor_job, resolve_actor_config  # noqa: E402
from clap_core.data.collect import CollectConfig, collect  # noqa: E402
from clap_core.planner import PlannerConfig, build_job as planner_job  # noqa: E402
from clap_core.planner.model import add_lora, qwen25_vl_3b_config, tiny_model_config  # noqa: E402
from clap_core.policy.base import History  # noqa: E402
from clap_core.policy.registry import make_policy  # noqa: E402
from clap_core.sim.cameras import CameraConfig  # noqa: E402
from clap_core.tasks.env import EnvConfig, TaskEnv  # noqa: E402
from clap_core.training import OptimConfig, train  # noqa: E402
from clap_core.training.loop import make_optimizer  # noqa: E402

TASK = "push_button+0"
GiB = 2 ** 30
DEVICE = "cpu" if ARGS.tiny else "cuda"
# per-device micro-batches: the planner's preset (16 x 4 accumulation), the actors' batch 192 over the paper's 4 GPUs
BATCH = {"planner": 2, "actor": 2, "rvt2": 2} if ARGS.tiny else {"planner": 16, "actor": 48, "rvt2": 48}


def timed_steps(model, params, loss_fn, batch: dict, optim: OptimConfig, samples: int) -> dict:
    """One warm-up step, then ARGS.steps timed ones on the same batch: samples/s and peak memory."""
    optimizer = make_optimizer(params, optim)
    autocast = torch.autocast("cuda", dtype=torch.bfloat16, enabled=DEVICE == "cuda")
    if DEVICE == "cuda":
        torch.cuda.synchronize()
        torch.cuda.reset_peak_memory_stats()
    for i in range(ARGS.steps + 1):
        if i == 1:
            if DEVICE == "cuda":
                torch.cuda.synchronize()
            start = time.perf_counter()
        with autocast:
            loss = loss_fn(model, batch)
        loss.backward()
        optimizer.step()
        optimizer.zero_grad(set_to_none=True)
    if DEVICE == "cuda":
        torch.cuda.synchronize()
    elapsed = time.perf_counter() - start
    return {"samples_per_s": samples * ARGS.steps / elapsed, "s_per_step": elapsed / ARGS.steps, "loss": float(loss),
            "peak_gib": torch.cuda.max_memory_allocated() / GiB if DEVICE == "cuda" else None}


def _to(batch: dict) -> dict:
    return {k: v.to(DEVICE) if isinstance(v, torch.Tensor) else v for k, v in batch.items()}


def planner_check(data: Path) -> tuple[str, dict]:
    from transformers import Qwen2_5_VLForConditionalGeneration

    size = 56 if ARGS.tiny else 224
    # the job gives the project's processor, conversations, collation and answer-only loss; the model is built here
    job = planner_job(data, PlannerConfig(model="tiny", image_size=size, language_plans=False, object_positions=False,
                                          augment=False, gradient_checkpointing=True))
    tokenizer = job.processor.tokenizer
    config = tiny_model_config(tokenizer, size) if ARGS.tiny else qwen25_vl_3b_config(tokenizer)
    with torch.device(DEVICE):
        model = Qwen2_5_VLForConditionalGeneration(config)  # float32 master weights, random
    model = job._checkpointing(add_lora(model, rank=8, alpha=32, vision="lora"))
    model.train()
    steps = job.train_dataset().sources["steps"][0]
    batch = _to(job.collate([steps[i % len(steps)] for i in range(BATCH["planner"])]))
    result = timed_steps(model, job.trainable_parameters(model), lambda m, b: job.loss(m, b)[0], batch,
                         OptimConfig(lr=3e-4), BATCH["planner"])
    trainable = sum(p.numel() for p in job.trainable_parameters(model))
    result |= {"parameters": sum(p.numel() for p in model.parameters()), "trainable": trainable,
               "tokens": int(batch["input_ids"].shape[1])}
    name = "tiny Qwen2.5-VL" if ARGS.tiny else "Qwen2.5-VL-3B architecture"
    return f"planner ({name}, LoRA vision+LLM, micro-batch {BATCH['planner']}, checkpointing)", result


def encoder_folders(root: Path) -> dict[str, str]:
    """The paper encoders' architectures as save_pretrained folders (configs and tokenizer, no weights)."""
    from transformers import CLIPTextConfig, Dinov2Config, SiglipConfig

    tokenizer = byte_tokenizer(77)
    special = dict(vocab_size=len(tokenizer), pad_token_id=256, bos_token_id=257, eos_token_id=257)
    configs = {"siglip": SiglipConfig(text_config=dict(max_position_embeddings=64, **special),
                                      vision_config=dict(image_size=224, patch_size=16)),
               "dinov2": Dinov2Config(image_size=224, patch_size=14),
               "clip": CLIPTextConfig(max_position_embeddings=77, **special)}
    for name, config in configs.items():
        config.save_pretrained(root / name)
        tokenizer.save_pretrained(root / name)
    return {name: str(root / name) for name in configs}


def actor_check(data: Path, baseline: str | None, folders: dict[str, str]) -> tuple[str, dict]:
    preset = "cpu" if ARGS.tiny else "paper"
    config = resolve_actor_config(preset, baseline=baseline)
    if ARGS.tiny:
        config = dataclasses.replace(config, view_size=64, patch_size=16, channels=16, width=32, heads=2,
                                     within_layers=1, joint_layers=1, text_length=48)
    key = baseline or "actor"
    job = actor_job(data, dataclasses.replace(config, val_fraction=0.0))
    sources = {} if ARGS.tiny else folders
    with torch.device(DEVICE):
        model = job.model_class(config, sources=sources, weights=False)
    model.train()
    dataset = job.train_dataset()
    batch = _to(job.collate([dataset[i % len(dataset)] for i in range(BATCH[key])]))
    result = timed_steps(model, job.trainable_parameters(model), lambda m, b: job.loss(m, b)[0], batch,
                         config.optim, BATCH[key])
    result |= {"parameters": sum(p.numel() for p in model.parameters()),
               "trainable": sum(p.numel() for p in job.trainable_parameters(model))}
    label = "RVT-2" if baseline else "CLAP actor"
    return f"{label} ({preset} preset, {config.view_size} px, batch {BATCH[key]})", result


def render_check(image_size: int) -> tuple[str, dict]:
    renderer = "tiny" if ARGS.tiny else "egl"
    env = TaskEnv(TASK, EnvConfig(cameras=CameraConfig(image_size), renderer=renderer))  # an egl that fails says so
    env.reset(0)
    env.observe()
    start = time.perf_counter()
    for _ in range(5):
        env.observe()
    seconds = (time.perf_counter() - start) / 5
    env.close()
    return f"observation rendering ({renderer}, 4 cameras of {image_size} px)", {"s_per_observation": seconds}


def policy_check(data: Path, root: Path, image_size: int) -> tuple[str, dict]:
    """CLAP (tiny planner and actor, one training step each) on the device: seconds per policy step."""
    planner = planner_job(data, PlannerConfig(model="tiny", image_size=56, language_plans=False, object_positions=False,
                                              augment=False, val_fraction=0.0, max_new_tokens=96))
    optim = OptimConfig(steps=1, epochs=None, batch_size=2, device="cpu")
    train(planner, root / "planner", optim)
    actor_config = dataclasses.replace(resolve_actor_config("cpu"), view_size=64, patch_size=16, channels=16, width=32,
                                       heads=2, within_layers=1, joint_layers=1, text_length=48, val_fraction=0.0)
    train(actor_job(data, actor_config), root / "actor", optim)
    policy = make_policy("clap", device=DEVICE, planner=root / "planner", actor=root / "actor")
    env = TaskEnv(TASK, EnvConfig(cameras=CameraConfig(image_size)))
    env.reset(0)
    policy.reset(env)
    observation = env.observe()
    policy.act(observation, env.instruction, History())  # warm-up (round 1 and round 2)
    start = time.perf_counter()
    for _ in range(ARGS.steps):
        policy.act(observation, env.instruction, History())
    env.close()
    return f"CLAP policy step on {DEVICE} (tiny planner + actor, free of the renderer)", \
        {"s_per_step": (time.perf_counter() - start) / ARGS.steps}


def _row(name: str, values: dict) -> str:
    shown = []
    for key, value in values.items():
        if value is None:
            continue
        shown.append(f"{key} {value:,}" if isinstance(value, int) else f"{key} {value:.4g}")
    return f"{name}: " + ", ".join(shown)


def main() -> None:
    if not ARGS.tiny and not torch.cuda.is_available():
        raise SystemExit("error: no CUDA device (run with --tiny to check the script on the CPU)")
    started = time.perf_counter()
    image_size = 48 if ARGS.tiny else 128
    with tempfile.TemporaryDirectory() as tmp:
        root = Path(tmp)
        data = root / "data"
        list(collect(data, CollectConfig(tasks=(TASK,), episodes_per_variation=1, image_size=image_size,
                                         followup_observations=1))[1])
        folders = encoder_folders(root / "encoders")
        checks = [planner_check(data), actor_check(data, None, folders), actor_check(data, "rvt2", folders),
                  render_check(image_size), policy_check(data, root / "runs", image_size)]
    device = torch.cuda.get_device_name() if DEVICE == "cuda" else f"cpu ({os.cpu_count()} cores)"
    lines = [f"bench/gpu_check.sh{' --tiny' if ARGS.tiny else ''} on {device}, torch {torch.__version__}, "
             f"{ARGS.steps} timed steps after one warm-up; {time.perf_counter() - started:.0f} s in all"]
    lines += [_row(name, values) for name, values in checks]
    text = "\n".join(lines) + "\n"
    print(text, end="")
    out = ARGS.out or (None if ARGS.tiny else Path(__file__).parent / "results" / "gpu.txt")
    if out is not None:
        out.parent.mkdir(parents=True, exist_ok=True)
        out.write_text(text)


if __name__ == "__main__":
    sys.exit(main())
