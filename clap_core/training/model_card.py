"""The model card every checkpoint carries (RUN/model/README.md): Hugging Face's metadata block (licence,
library, tags) and what a reader needs before using the folder: what the model is, what data it read, how far
it trained, its latest validation figures and how to load it."""

from __future__ import annotations

from pathlib import Path

LOADERS = {"planner": "from clap_core.planner import Planner\nplanner = Planner.from_pretrained(RUN)",
           "actor": "from clap_core.actor import Actor\nactor = Actor.from_pretrained(RUN)",
           "rvt2": "from clap_core.actor import RVT2\nrvt2 = RVT2.from_pretrained(RUN)"}
WHAT = {"planner": "CLAP's coarse task planner (Qwen2.5-VL): the sub-task's plan, the task-related objects, the step "
                   "instruction and a 3D keypoint as pixels on three projected views",
        "actor": "CLAP's fine-grained action predictor (SigLIP + DINOv2 + 3D position embedding, RVT-2 multi-view "
                 "transformer): the gripper action on the views zoomed around the planner's keypoint",
        "rvt2": "the RVT-2 baseline: a coarse and a fine multi-view transformer, from scratch, on the task description"}


def model_card(config: dict, step: int, total: int, validation: dict) -> str:
    """The card's text for a run of `config` (the run folder's config.json) at `step` of `total`."""
    job = config.get("job", {})
    kind = "rvt2" if job.get("baseline") == "rvt2" else config.get("kind", "model")
    data = job.get("data_dir") or job.get("actor", {}).get("data_dir") or "the data folder"
    vocabulary = job.get("grounding_vocabulary", {})
    lines = ["---", "license: apache-2.0", "library_name: pytorch", "pipeline_tag: robotics",
             "tags:", "- robotics", "- manipulation", "- gembench", "- clap", f"- {kind}", "---", "",
             f"# {kind}", "", f"{WHAT.get(kind, kind)}.", "",
             f"Trained with `clap {'finetune-planner' if kind == 'planner' else 'train-actor'}` for {step} of {total} "
             f"optimiser steps on `{data}`"
             + (f" ({len(vocabulary['variations'])} variations)" if vocabulary.get("variations") else "") + "."]
    if vocabulary:
        clean = not vocabulary.get("test_level_variations") and not vocabulary.get("held_out_pairs_shown")
        lines.append("Its data hold " + ("no test-level variation and no pairing a test level holds out (the clean "
                                         "protocol)." if clean else "test-level data: not a clean GemBench model."))
    if validation:
        figures = ", ".join(f"{k.removeprefix('val/')} {v:.4g}" for k, v in validation.items() if k != "step")
        lines += ["", f"Validation at step {validation.get('step', step)}: {figures}."]
    lines += ["", "```python", LOADERS.get(kind, "").replace("RUN", '"path/to/run"'), "```", "",
              "The run folder's `config.json` holds the whole resolved configuration and the code's provenance; "
              "`metrics.jsonl` every logged step.", ""]
    return "\n".join(lines)


def write_model_card(folder: Path, config: dict, step: int, total: int, validation: dict) -> None:
    (Path(folder) / "README.md").write_text(model_card(config, step, total, validation))
