"""The trained planner at inference: `Planner.from_pretrained(run_dir)`, then one session per episode.

    planner = Planner.from_pretrained("runs/planner")
    session = planner.session("open the top drawer")
    out = session.step(views)        # views: the full scene's canonical Views (rgb used)
    out.step, out.keypoint           # the step instruction for the actor, the 3D keypoint to zoom at
    if out.error: out = session.step(views, sample=True)   # a retry with sampling

Round 1 (the plan of the current sub-task) runs when a sub-task begins: at the first call, and at the
first call after one whose step was the last step of the current plan (that step has been executed by
the time of this call). Without the previous step as input (the last-step ablation) round 1 gives the
whole plan and runs once; in one-round mode it never runs. Round 2 runs at every call. A call whose
output does not parse keeps the session as it was (the same rounds run again on the next call) and
reports the typed error in `PlannerStep.error` instead of raising.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field
from pathlib import Path

import torch

from ..data.trajectories import INITIAL_STEP
from ..errors import UsageError
from ..geometry import ViewGeometry, Views, point_from_pixels
from ..training import from_plain, model_dir, read_config
from . import prompts
from .config import PlannerConfig
from .encoding import Encoder
from .model import TINY, load_planner, load_processor
from .prompts import Conversation, PlannerOutputError


def generate(model, encoder: Encoder, conversation: Conversation, max_new_tokens: int, sample: bool = False,
             temperature: float = 0.7, top_p: float = 0.9, seed: int = 0) -> tuple[str, int]:
    """The model's answer to a conversation's prompt (greedy, or sampled with `seed`), and its token count."""
    device = next(model.parameters()).device
    inputs = {k: v.to(device) for k, v in encoder.prompt_inputs(conversation).items()}
    settings = dict(do_sample=True, temperature=temperature, top_p=top_p) if sample else dict(do_sample=False)
    with torch.random.fork_rng(devices=[device] if device.type == "cuda" else []), torch.no_grad():
        torch.manual_seed(seed)  # sampling draws from torch's generator: seeded here, restored after
        out = model.generate(**inputs, max_new_tokens=max_new_tokens, pad_token_id=encoder.pad_id,
                             eos_token_id=encoder.eos_id, **settings)
    new = out[0, inputs["input_ids"].shape[1]:]
    return encoder.tokenizer.decode(new, skip_special_tokens=True), int(len(new))


@dataclass
class PlannerStep:
    """One planner call. On error the fields the failed round would have given are None (objects empty)."""

    objects: dict[str, torch.Tensor] = field(default_factory=dict)  # name -> (3, 2) pixels (top, front, side)
    plan: list[str] | None = None  # the current sub-task's plan (the whole plan without the last step)
    step: str | None = None  # the step instruction for the actor
    keypoint_pixels: torch.Tensor | None = None  # (3, 2)
    keypoint: torch.Tensor | None = None  # (3,) world metres
    raw: dict[str, str] = field(default_factory=dict)  # "plan" / "step": the generated texts
    error: PlannerOutputError | None = None
    planned: bool = False  # round 1 ran in this call
    generated_tokens: int = 0
    seconds: float = 0.0


class Planner:
    def __init__(self, model, processor, config: PlannerConfig):
        self.model, self.config = model.eval(), config
        self.encoder = Encoder(processor)
        self.geometry = ViewGeometry(resolution=config.image_size)

    @classmethod
    def from_pretrained(cls, run_dir: Path | str, device: str | torch.device | None = None) -> "Planner":
        """A run folder written by `clap finetune-planner` (clap_core.training.train with a PlannerJob)."""
        run = read_config(run_dir)
        if run.get("kind") != "planner":
            raise UsageError(f"{run_dir} holds a {run.get('kind')} run, not a planner")
        config = from_plain(PlannerConfig, run["job"]["planner"] | {"optim": run["optim"]})
        device = torch.device(device or ("cuda" if torch.cuda.is_available() else "cpu"))
        dtype = torch.bfloat16 if device.type == "cuda" else torch.float32
        folder = model_dir(run_dir)
        model = load_planner(folder, None if config.model == TINY else config.model, dtype=dtype)
        return cls(model.to(device), load_processor(str(folder), config.image_size), config)

    def session(self, instruction: str, seed: int = 0) -> "PlannerSession":
        return PlannerSession(self, instruction, seed)


class PlannerSession:
    def __init__(self, planner: Planner, instruction: str, seed: int = 0):
        self.planner, self.instruction, self.seed = planner, instruction, seed
        self.options = planner.config.prompt_options
        self.previous_step = INITIAL_STEP
        self.plan: list[str] | None = None
        self.plan_done = False  # the last step of `plan` was the previous step: the next call plans again
        self.calls = 0

    def needs_plan(self) -> bool:
        return self.options.reason_plan and (self.plan is None or (self.plan_done and self.options.last_step))

    def _generate(self, conversation: Conversation, sample: bool) -> tuple[str, int]:
        cfg = self.planner.config
        return generate(self.planner.model, self.planner.encoder, conversation, cfg.max_new_tokens, sample,
                        cfg.temperature, cfg.top_p, seed=self.seed * 1_000_003 + self.calls)

    def step(self, views: Views, sample: bool = False) -> PlannerStep:
        start, cfg = time.perf_counter(), self.planner.config
        rgb = views.rgb
        if rgb.shape[-4:] != (3, 3, cfg.image_size, cfg.image_size):
            raise UsageError(f"the planner reads 3 views of {cfg.image_size} px RGB, got rgb of shape {tuple(rgb.shape)}")
        self.calls += 1
        out = PlannerStep(plan=self.plan)
        try:
            plan = self.plan
            if self.needs_plan():
                prompt = prompts.round1_prompt(self.instruction, self.previous_step, self.options)
                out.raw["plan"], n = self._generate(Conversation("plan", prompt, ""), sample)
                out.generated_tokens += n
                plan, out.planned = prompts.parse_plan(out.raw["plan"]), True
                self.plan, self.plan_done, out.plan = plan, False, plan
            prompt = prompts.round2_prompt(self.instruction, plan or [], self.previous_step, self.options)
            out.raw["step"], n = self._generate(Conversation("step", prompt, "", images=rgb.detach().cpu().float()),
                                                sample)
            out.generated_tokens += n
            answer = prompts.parse_round2(out.raw["step"], cfg.image_size, self.options)
        except PlannerOutputError as e:
            out.error = e
        else:
            out.objects, out.step, out.keypoint_pixels = answer.objects, answer.step, answer.keypoint_pixels
            out.keypoint = point_from_pixels(answer.keypoint_pixels, self.planner.geometry)
            self.previous_step = answer.step
            self.plan_done = plan is not None and answer.step == plan[-1]
        out.seconds = time.perf_counter() - start
        return out
