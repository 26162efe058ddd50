"""Conversations -> model inputs through the model's own processor and chat template (the same path for
the tiny and the pretrained model). A training batch is each conversation's prompt, as the processor
renders it for generation, followed by its answer's tokens and the end-of-turn token; the loss reads
the answer tokens only, so training sees exactly the token sequence generation produces. The batch also says
where each point value of an answer is written (the pointer head's queries and targets)."""

from __future__ import annotations

import torch

from .model import EOS, IGNORE
from .pointer import query_token_indices
from .prompts import VIEW_NAMES, Conversation, object_name_spans

# per-token inputs of the processor, and the value that pads each
TOKEN_FIELDS = {"input_ids": None, "attention_mask": 0, "mm_token_type_ids": 0}


def view_images(rgb: torch.Tensor) -> list[torch.Tensor]:
    """(3 views, 3, R, R) RGB in [0, 1] -> the processor's images (uint8, channel-first)."""
    return list(rgb.mul(255).round_().clamp_(0, 255).to(torch.uint8).unbind(0))


class Encoder:
    def __init__(self, processor):
        self.processor = processor
        self.tokenizer = processor.tokenizer
        self.pad_id = self.tokenizer.pad_token_id
        self.eos_id = self.tokenizer.convert_tokens_to_ids(EOS)

    def prompt_inputs(self, conversation: Conversation) -> dict[str, torch.Tensor]:
        """One prompt, ready for `generate` (batch of one)."""
        content = [{"type": "image"} for _ in VIEW_NAMES] if conversation.images is not None else []
        messages = [{"role": "user", "content": content + [{"type": "text", "text": conversation.prompt}]}]
        text = self.processor.apply_chat_template(messages, add_generation_prompt=True, tokenize=False)
        images = view_images(conversation.images) if conversation.images is not None else None
        return dict(self.processor(text=[text], images=images, return_tensors="pt"))

    def answer_ids(self, answer: str) -> list[int]:
        return self.tokenizer(answer, add_special_tokens=False)["input_ids"] + [self.eos_id]

    def answer_labels(self, conversation: Conversation, answer: torch.Tensor) -> torch.Tensor:
        """`answer` (its `answer_ids`, end-of-turn included) where the conversation's `text_loss` trains them,
        IGNORE elsewhere: every token ("all"), the tokens of its object names ("names": a token counts if it
        overlaps a name) or none."""
        if conversation.text_loss == "all":
            return answer
        keep = torch.zeros(len(answer), dtype=torch.bool)
        spans = torch.tensor(object_name_spans(conversation.answer) if conversation.text_loss == "names" else [])
        if len(spans):
            offsets = torch.tensor(self.tokenizer(conversation.answer, add_special_tokens=False,
                                                  return_offsets_mapping=True)["offset_mapping"]).reshape(-1, 2)
            overlaps = (offsets[:, :1] < spans[:, 1]) & (offsets[:, 1:] > spans[:, 0])  # (tokens, names)
            keep[:len(offsets)] = overlaps.any(1)
        return answer.masked_fill(~keep, IGNORE)

    def training_batch(self, conversations: list[Conversation]) -> dict[str, torch.Tensor]:
        """Right-padded prompt + answer sequences with labels on the answer tokens its `text_loss` trains
        (`answer_labels`); the images of all
        conversations that have them, in order; pointer_rows, pointer_tokens (the batch row and position of
        the token before each point value's first digit), pointer_images (its top view's index among the
        batch's images) and pointer_targets ((Q, 3, 2) pixels)."""
        rows, vision = [], {"pixel_values": [], "image_grid_thw": []}
        pointer = {"pointer_rows": [], "pointer_tokens": [], "pointer_images": [], "pointer_targets": []}
        images_before = 0
        for b, conv in enumerate(conversations):
            inputs = self.prompt_inputs(conv)
            answer = torch.tensor(self.answer_ids(conv.answer))
            prompt_len = inputs["input_ids"].shape[1]
            row = {"input_ids": torch.cat([inputs["input_ids"][0], answer]),
                   "attention_mask": torch.ones(prompt_len + len(answer), dtype=torch.long),
                   "mm_token_type_ids": torch.cat([inputs["mm_token_type_ids"][0],
                                                   torch.zeros(len(answer), dtype=inputs["mm_token_type_ids"].dtype)]),
                   "labels": torch.cat([torch.full((prompt_len,), IGNORE), self.answer_labels(conv, answer)])}
            rows.append(row)
            for key in vision:
                if key in inputs:
                    vision[key].append(inputs[key])
            if conv.images is not None:
                tokens, targets = query_token_indices(self.tokenizer, conv.answer)
                pointer["pointer_rows"] += [b] * len(tokens)
                pointer["pointer_tokens"] += [prompt_len + t for t in tokens]
                pointer["pointer_images"] += [images_before] * len(tokens)
                pointer["pointer_targets"] += targets
                images_before += len(VIEW_NAMES)
        length = max(len(r["input_ids"]) for r in rows)
        pads = TOKEN_FIELDS | {"input_ids": self.pad_id, "labels": IGNORE}
        batch = {key: torch.stack([torch.nn.functional.pad(r[key], (0, length - len(r[key])), value=pad)
                                   for r in rows]) for key, pad in pads.items()}
        batch |= {key: torch.cat(values) for key, values in vision.items() if values}
        batch |= {key: torch.tensor(values, dtype=torch.long) for key, values in pointer.items() if key != "pointer_targets"}
        batch["pointer_targets"] = (torch.stack(pointer["pointer_targets"]).float() if pointer["pointer_targets"]
                                    else torch.zeros(0, len(VIEW_NAMES), 2))
        return batch
