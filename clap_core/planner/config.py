"""The planner's training configuration: model, fine-tuning, the data mixture with Table 3's ablation
switches, generation, and the nested optimiser settings; presets in examples/configs/planner-*.yaml."""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from ..errors import UsageError
from ..training import OptimConfig, resolve_job_config
from .decoding import DECODINGS
from .model import TOKENIZER_SPACES, VISION_MODES
from .prompts import TEXT_LOSSES, PromptOptions

LEVEL_CHOICES = ("train", "l1", "l2", "l3", "l4")
MAX_IMAGE_SIZE = 1008  # px a view side (36 x 36 merged patches): far past the default 224


@dataclass(frozen=True)
class PlannerConfig:
    model: str = "tiny"  # "tiny" | a Hugging Face id (Qwen/Qwen2.5-VL-3B-Instruct) | a local folder
    lora_rank: int = 8  # LoRA on the language model: used when starting from pretrained weights
    lora_alpha: int = 32
    # pretrained models: the vision tower's LoRA adapters (lora, the paper's), the whole tower trained (full) or
    # frozen; the merger stays frozen (clap_core.planner.model.VISION_MODES says why lora)
    vision: str = "lora"
    gradient_checkpointing: bool = False  # recompute each layer in the backward pass: far less activation memory
    # the tiny model only: pixels read out of the views by a pointer head (clap_core.planner.pointer) beside the
    # text loss; a pretrained Qwen keeps its own architecture and writes its coordinates itself
    pointer_head: bool = False
    pointer_weight: float = 1.0  # the pointer loss's weight beside the text loss
    pointer_offsets: bool = False  # the pointer also regresses each point's offset from its patch centre
    decoding: str = "grammar"  # validation's decoding (clap_core.planner.decoding): grammar | free
    image_size: int = 224  # px per canonical view (a multiple of 28: 14 px patches merged 2 x 2)
    # the tiny model only: its vision tower's patch side, 14 (Qwen's) or 7 (merged 4 x 4, so the language model
    # reads as many tokens a view while the pointer reads a patch grid twice as fine)
    patch_size: int = 14
    # the tiny model only: its tokenizer's spaces (model.TOKENIZER_SPACES), merged into the next word or apart
    tokenizer_spaces: str = "merged"
    # the data mixture: how many passes over each dataset one epoch makes (1: each sample once)
    trajectory_weight: float = 1.0
    language_plan_weight: float = 1.0
    object_position_weight: float = 1.0
    # Table 3's switches
    language_plans: bool = True  # language-plan data (round 1)
    object_positions: bool = True  # object-position data
    last_step: bool = True  # the previous step instruction is an input
    reason_plan: bool = True  # two rounds (text-only plan, then the views); False: one round from the task
    reason_objects: bool = True  # round 2 names the task-related objects and their pixels first
    # which levels' variations the language plans and the object scenes cover (recorded with every run)
    plan_levels: tuple[str, ...] = ("train",)
    object_levels: tuple[str, ...] = ("train",)
    # the object library's scenes (`clap collect --library-scenes`), part of no level, join the object-position
    # data when the data folder holds them: the grounding corpus that stands in for a VLM's pretraining
    object_library: bool = True
    object_library_weight: float = 1.0  # its passes per epoch, as the other sources' weights
    # which tokens of the library's answers the language model learns to write (TEXT_LOSSES): "all"; "names", the
    # object names and not their digits (asked to find a "teal cup", it writes "teal cup": every colour the
    # training scenes show becomes a word it can write, as a pretrained VLM's language would give); "none", the pointer only (the names
    # still form its queries). true / false, as older run folders hold, read as "all" / "none".
    object_library_text_loss: str | bool = "all"
    plan_paraphrases: int = 2  # template paraphrases of each plan besides the canonical one
    # the share of round-1 conversations (both sources) whose colours are redrawn each epoch, never to a colour
    # a test variation of the task names (clap_core.data.language_plans.recolour): the tiny LM learns to copy
    # the task's colour into its plan, as a pretrained one does, instead of the training variations' colours
    plan_recolour: float = 0.0
    followups: int = 5  # m: follow-up observations per keyframe used from the trajectories
    augment: bool = True  # SE(3) augmentation of the trajectory samples (as the paper)
    trajectory_draws: int = 1  # augmented draws of every trajectory observation per epoch (at most view_draws)
    view_cache: bool = False  # keep rendered views in DATA_DIR/.planner-cache: pays from the second pass over the data
    view_draws: int = 4  # fixed pool of augmentation draws per sample, cycled over epochs (what makes it cacheable)
    val_fraction: float = 0.1  # episodes held out by seed when no validation folder is given
    val_samples: int = 32  # per kind (step, plan, objects): validation generates, so it is capped
    max_new_tokens: int = 320
    temperature: float = 0.7  # for `step(views, sample=True)`
    top_p: float = 0.9
    seed: int = 0
    optim: OptimConfig = field(default_factory=OptimConfig)

    def __post_init__(self):
        for name in ("plan_levels", "object_levels"):  # YAML and JSON give lists
            object.__setattr__(self, name, tuple(getattr(self, name)))
        if isinstance(self.object_library_text_loss, bool):
            object.__setattr__(self, "object_library_text_loss", "all" if self.object_library_text_loss else "none")
        problems = []
        if not 28 <= self.image_size <= MAX_IMAGE_SIZE or self.image_size % 28:
            problems.append(f"image_size must be a multiple of 28 in 28..{MAX_IMAGE_SIZE}, got {self.image_size}")
        for name in ("trajectory_weight", "language_plan_weight", "object_position_weight", "object_library_weight",
                     "temperature", "pointer_weight"):
            if getattr(self, name) < 0:
                problems.append(f"{name} must not be negative, got {getattr(self, name)}")
        for name in ("lora_rank", "lora_alpha", "max_new_tokens", "view_draws", "trajectory_draws"):
            if getattr(self, name) < 1:
                problems.append(f"{name} must be at least 1, got {getattr(self, name)}")
        if not 0 <= self.plan_recolour <= 1:
            problems.append(f"plan_recolour is a share in [0, 1], got {self.plan_recolour}")
        if not 0 < self.top_p <= 1:
            problems.append(f"top_p must lie in (0, 1], got {self.top_p}")
        if not 0 <= self.val_fraction < 1:
            problems.append(f"val_fraction must lie in [0, 1), got {self.val_fraction}")
        for name in ("plan_levels", "object_levels"):
            bad = [lvl for lvl in getattr(self, name) if lvl not in LEVEL_CHOICES]
            if bad or not getattr(self, name):
                problems.append(f"{name} lists levels among {', '.join(LEVEL_CHOICES)}, got {list(getattr(self, name))}")
        if self.object_library_text_loss not in TEXT_LOSSES:
            problems.append(f"object_library_text_loss is one of {', '.join(TEXT_LOSSES)}, got "
                            f"{self.object_library_text_loss!r}")
        elif self.object_library_text_loss == "none" and not self.pointer_head:
            problems.append("object_library_text_loss none leaves the library's scenes only the pointer's loss: "
                            "it needs pointer_head")
        if self.pointer_offsets and not self.pointer_head:
            problems.append("pointer_offsets refines the pointer head's readout: it needs pointer_head")
        if self.patch_size not in (7, 14):
            problems.append(f"patch_size is 14 or 7, got {self.patch_size}")
        elif self.patch_size != 14 and self.model != "tiny":
            problems.append("patch_size 7 is for the tiny model only: a pretrained Qwen keeps its own 14 px patches "
                            f"(model {self.model!r})")
        if self.tokenizer_spaces not in TOKENIZER_SPACES:
            problems.append(f"tokenizer_spaces is one of {', '.join(TOKENIZER_SPACES)}, got {self.tokenizer_spaces!r}")
        elif self.tokenizer_spaces != "merged" and self.model != "tiny":
            problems.append(f"tokenizer_spaces {self.tokenizer_spaces} is for the tiny model only: a pretrained Qwen "
                            f"keeps its own tokenizer (model {self.model!r})")
        if self.pointer_head and self.model != "tiny":
            problems.append("pointer_head is for the tiny model only: a pretrained Qwen keeps its own architecture "
                            f"and writes its coordinates itself (model {self.model!r})")
        if self.trajectory_draws > 1 and not self.augment:
            problems.append("trajectory_draws > 1 repeats identical samples without augmentation")
        if self.trajectory_draws > self.view_draws:
            problems.append(f"an epoch's trajectory_draws ({self.trajectory_draws}) need as many draws in the pool "
                            f"(view_draws {self.view_draws})")
        if self.vision not in VISION_MODES:
            problems.append(f"vision is one of {', '.join(VISION_MODES)}, got {self.vision!r}")
        if self.decoding not in DECODINGS:
            problems.append(f"decoding is one of {', '.join(DECODINGS)}, got {self.decoding!r}")
        if self.language_plans and not self.reason_plan:
            problems.append("language plans train the plan round, which one-round planning (reason_plan false, "
                            "--no-reason-plan) never runs: also turn them off (--no-language-plans)")
        if problems:
            raise UsageError("; ".join(problems))

    @property
    def prompt_options(self) -> PromptOptions:
        return PromptOptions(self.last_step, self.reason_plan, self.reason_objects)


# command-line flag -> config field it turns off
ABLATION_FLAGS = {"no_language_plans": "language_plans", "no_object_positions": "object_positions",
                  "no_last_step": "last_step", "no_reason_plan": "reason_plan", "no_reason_objects": "reason_objects"}


def resolve_planner_config(preset: str | None = "cpu", config: Path | None = None, *, model: str | None = None,
                           steps: int | None = None, epochs: float | None = None, batch_size: int | None = None,
                           grad_accum: int | None = None, lr: float | None = None, lora_rank: int | None = None,
                           lora_alpha: int | None = None, vision: str | None = None, val_every: int | None = None, device: str | None = None,
                           decoding: str | None = None, seed: int | None = None, **ablations: bool) -> PlannerConfig:
    """Defaults, then the preset (examples/configs/planner-<preset>.yaml), then `config`, then the flags
    (None: not given). `ablations`: the --no-* flags by their names in ABLATION_FLAGS, True to switch off."""
    unknown = sorted(set(ablations) - set(ABLATION_FLAGS))
    if unknown:
        raise UsageError(f"unknown planner switch(es) {', '.join(unknown)}; known: {', '.join(ABLATION_FLAGS)}")
    if steps is not None and epochs is not None:
        raise UsageError("give --steps or --epochs, not both")
    overrides: dict[str, Any] = {"model": model, "lora_rank": lora_rank, "lora_alpha": lora_alpha, "vision": vision,
                                 "decoding": decoding}
    overrides |= {ABLATION_FLAGS[flag]: False for flag, off in ablations.items() if off}
    optim = {"steps": steps, "epochs": epochs, "batch_size": batch_size, "grad_accum": grad_accum, "lr": lr,
             "val_every": val_every, "device": device, "seed": seed}
    return resolve_job_config(PlannerConfig, "planner", preset, config, overrides, optim)
