"""The trained planner at inference: `Planner.from_pretrained(run_dir)`, then one session per episode.

    planner = Planner.from_pretrained("runs/planner")
    session = planner.session("open the top drawer")
    out = session.step(env.observe())   # an Observation (fused and rendered here), or the canonical Views
    out.step, out.keypoint              # the step instruction for the actor, the 3D keypoint to zoom at
    if out.error: out = session.step(views, sample=True)   # a retry with sampling

Answers are decoded under their grammar by default (clap_core.planner.decoding: every answer parses);
`decoding="free"` generates freely and parses strictly.

Round 1 (the plan of the current sub-task) runs when a sub-task begins: at the first call, and at the
first call after one whose step was the last step of the current plan (that step has been executed by
the time of this call). Which plan step a generated step is, is the plan step most like it (word
sequence similarity, `plan_position`), so a paraphrased or slightly wrong last step still ends the
sub-task. Without the previous step as input (the last-step ablation) round 1 gives the whole plan and
runs once; in one-round mode it never runs. Round 2 runs at every call. A call whose
output does not parse keeps the session as it was (the same rounds run again on the next call) and
reports the typed error in `PlannerStep.error` instead of raising. The keypoint is lifted from its
pixels in the three views; under a pointer head each view's estimate weighs by how sure its readout is
(`PlannerStep.keypoint_spread`), so a view that cannot see the point gives way to those that can.
"""

from __future__ import annotations

import difflib
import time
from dataclasses import dataclass, field
from pathlib import Path

import torch

from ..data.trajectories import INITIAL_STEP
from ..errors import UsageError
from ..geometry import ViewGeometry, Views, fuse_observation, point_from_pixels, render_views, stack_frames
from ..tasks.env import Observation
from ..training import from_plain, model_dir, read_config
from . import prompts
from .config import PlannerConfig
from .decoding import Answer, Decoder
from .encoding import Encoder
from .model import TINY, load_planner, load_processor
from .prompts import Conversation, PlannerOutputError

# a generated step counts as a plan step only if at least this similar to it (difflib ratio over words)
SAME_STEP = 0.5


def plan_position(step: str, plan: list[str]) -> int | None:
    """The index of the plan step most like `step` (word-sequence similarity; the later one on a tie), or
    None when none is at least SAME_STEP alike."""
    words = step.lower().split()
    scores = [difflib.SequenceMatcher(None, words, s.lower().split()).ratio() for s in plan]
    best = max(range(len(plan)), key=lambda i: (scores[i], i), default=None)
    return best if best is not None and scores[best] >= SAME_STEP else None


@dataclass
class PlannerStep:
    """One planner call. On error the fields the failed round would have given are None (objects empty)."""

    objects: dict[str, torch.Tensor] = field(default_factory=dict)  # name -> (3, 2) pixels (top, front, side)
    plan: list[str] | None = None  # the current sub-task's plan (the whole plan without the last step)
    step: str | None = None  # the step instruction for the actor
    keypoint_pixels: torch.Tensor | None = None  # (3, 2)
    keypoint: torch.Tensor | None = None  # (3,) world metres
    keypoint_spread: torch.Tensor | None = None  # (3, 2) a pointer's spread in pixels per view and axis, else None
    raw: dict[str, str] = field(default_factory=dict)  # "plan" / "step": the generated texts
    error: PlannerOutputError | None = None
    planned: bool = False  # round 1 ran in this call
    generated_tokens: int = 0  # tokens the model chose (text the grammar forced not counted)
    forwards: int = 0  # forward passes of the model, prefills included
    seconds: float = 0.0


class Planner:
    def __init__(self, model, processor, config: PlannerConfig, decoding: str | None = None):
        self.model, self.config = model.eval(), config
        self.encoder = Encoder(processor)
        self.geometry = ViewGeometry(resolution=config.image_size)
        self.decoder = Decoder.for_config(self.model, self.encoder, config, decoding)

    @classmethod
    def from_pretrained(cls, run_dir: Path | str, device: str | torch.device | None = None,
                        decoding: str | None = None) -> "Planner":
        """A run folder written by `clap finetune-planner` (clap_core.training.train with a PlannerJob);
        `decoding`: "grammar" or "free" (None: the run's own setting, grammar unless it said otherwise)."""
        run = read_config(run_dir)
        if run.get("kind") != "planner":
            raise UsageError(f"{run_dir} holds a {run.get('kind')} run, not a planner")
        job = run.get("job")
        planner = job.get("planner") if isinstance(job, dict) else None
        config = from_plain(PlannerConfig, planner | {"optim": run.get("optim", {})} if isinstance(planner, dict)
                            else planner, str(Path(run_dir) / "config.json"))
        device = torch.device(device or ("cuda" if torch.cuda.is_available() else "cpu"))
        dtype = torch.bfloat16 if device.type == "cuda" else torch.float32
        folder = model_dir(run_dir)
        model = load_planner(folder, None if config.model == TINY else config.model, dtype=dtype)
        return cls(model.to(device), load_processor(str(folder), config.image_size), config, decoding)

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

    def _generate(self, out: "PlannerStep", conversation: Conversation, sample: bool) -> Answer:
        answer = self.planner.decoder.answer(conversation, sample, seed=self.seed * 1_000_003 + self.calls)
        out.generated_tokens += answer.tokens
        out.forwards += answer.forwards
        return answer

    def views(self, seen: Observation | Views) -> Views:
        """The canonical views the planner reads: given, or fused and rendered from a live observation."""
        if isinstance(seen, Views):
            return seen
        if isinstance(seen, Observation):
            cloud = fuse_observation(stack_frames(seen.frames))
            return render_views(cloud.points, cloud.colors, self.planner.geometry)
        raise UsageError(f"the planner reads an Observation (env.observe()) or canonical Views, got {type(seen).__name__}")

    def step(self, seen: Observation | Views, sample: bool = False) -> PlannerStep:
        start, cfg = time.perf_counter(), self.planner.config
        rgb = self.views(seen).rgb
        if rgb.shape[-4:] != (3, 3, cfg.image_size, cfg.image_size):
            raise UsageError(f"the planner reads 3 views of {cfg.image_size} px RGB, got rgb of shape {tuple(rgb.shape)}")
        self.calls += 1
        out = PlannerStep(plan=self.plan)
        try:
            plan = self.plan
            if self.needs_plan():
                prompt = prompts.round1_prompt(self.instruction, self.previous_step, self.options)
                out.raw["plan"] = self._generate(out, Conversation("plan", prompt, ""), sample).text
                plan, out.planned = prompts.parse_plan(out.raw["plan"]), True
                self.plan, self.plan_done, out.plan = plan, False, plan
            prompt = prompts.round2_prompt(self.instruction, plan or [], self.previous_step, self.options)
            generated = self._generate(out, Conversation("step", prompt, "", images=rgb.detach().cpu().float()), sample)
            out.raw["step"] = generated.text
            answer = prompts.parse_round2(out.raw["step"], cfg.image_size, self.options)
        except PlannerOutputError as e:
            out.error = e
        else:
            out.objects, out.step, out.keypoint_pixels = answer.objects, answer.step, answer.keypoint_pixels
            # a pointer's readout weighs each view by how sure it is (geometry.point_from_pixels)
            out.keypoint_spread = generated.spread_by_key().get("keypoint")
            out.keypoint = point_from_pixels(answer.keypoint_pixels, self.planner.geometry, spread=out.keypoint_spread)
            self.previous_step = answer.step
            self.plan_done = plan is not None and plan_position(answer.step, plan) == len(plan) - 1
        out.seconds = time.perf_counter() - start
        return out
