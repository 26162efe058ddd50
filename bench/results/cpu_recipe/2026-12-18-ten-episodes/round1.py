"""Round 1 (text only) of a planner on variations it may never have seen: the plan it generates under grammar
decoding, and, teacher-forced on the true plan, the probability it gives the instruction's colour where the plan
first writes it, beside its top three choices there.
    python round1.py PLANNER_RUN pick_up_cup+12:olive,push_button+13:azure,..."""
import sys

import torch

from clap_core.data.trajectories import INITIAL_STEP
from clap_core.planner import prompts
from clap_core.planner.prompts import Conversation
from clap_core.planner.session import Planner
from clap_core.tasks.registry import make_task

planner = Planner.from_pretrained(sys.argv[1], device="cpu")
encoder, tokenizer = planner.encoder, planner.encoder.tokenizer
for variation, colour in (arg.split(":") for arg in sys.argv[2].split(",")):
    task = make_task(variation)
    instruction, plan = task.instructions()[0], task.plan().to_json()[0]
    prompt = prompts.round1_prompt(instruction, INITIAL_STEP, planner.config.prompt_options)
    generated = planner.decoder.answer(Conversation("plan", prompt, ""), False, seed=0).text
    batch = encoder.training_batch([Conversation("plan", prompt, prompts.round1_answer(plan))])
    ids, labels = batch["input_ids"][0], batch["labels"][0]
    with torch.no_grad():
        logits = planner.model.vlm(input_ids=batch["input_ids"], attention_mask=batch["attention_mask"]).logits[0]
    start = int((labels != -100).nonzero()[0])
    at = next(i for i in range(start, len(ids)) if tokenizer.decode([int(ids[i])]).strip() == colour)
    p = logits[at - 1].softmax(-1)
    top = ", ".join(f"{tokenizer.decode([int(i)]).strip()!r} {float(q):.3f}" for q, i in zip(*p.topk(3)))
    print(f"{variation} {instruction!r}\n  true plan: {plan}\n  generated: {generated}\n"
          f"  p({colour!r}) = {float(p[ids[at]]):.3f}; top: {top}")
