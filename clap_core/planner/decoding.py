"""How the planner writes an answer: greedy or sampled generation, free or constrained by the answer's grammar,
and, for a planner with a pointer head, its pixels read out of the views.

Constrained decoding (`grammar`, the default) masks every next token with xgrammar's matcher: the answer's
keys and their order are fixed, every pixel is an integer inside the image, object names, plan steps and the
step instruction are free text (printable ASCII without quote, backslash or bracket, starting with a
letter or digit), so every answer parses. xgrammar because it is the maintained engine behind vLLM, SGLang and
TensorRT-LLM, compiles a grammar for the tiny byte-level vocabulary in milliseconds, masks a token in
microseconds and says which text the grammar forces next. The grammar bounds every part (at most MAX_OBJECTS
objects, MAX_PLAN_STEPS plan steps, strings of at most TEXT_CHARS characters), and generation may run as many
tokens as the longest answer it allows has characters, so no answer is cut off.

Forced text costs no forward pass of its own: the loop (`Decoder._constrained`, on the model's KV cache)
appends what the grammar forces (keys, punctuation) to the chosen token, and, for a planner with a pointer
head, the digits of a point value as the pointer reads them (its query is the hidden state of the token
before the first digit, as in training), then feeds all of it in one forward. The answer's forced opening
('{"objects') is fed with the prompt, and a forced close after the last point value (the keypoint's ']]}')
is written without a forward. The answer is kept in the
tokenizer's own tokenization of its text (the prefix that re-tokenizing changes is fed again), the one
training used. `free` is plain transformers generation with the strict parser (and the pointer's readout
written in afterwards), which is how the raw parse rate stays measurable.
"""

from __future__ import annotations

import re
from dataclasses import dataclass

import torch

from ..errors import UsageError
from . import prompts
from .encoding import Encoder
from .pointer import GroundedPlanner, rewrite_points
from .prompts import N_VIEWS, Conversation, PromptOptions

DECODINGS = ("grammar", "free")
MAX_OBJECTS = 6
MAX_PLAN_STEPS = 10
TEXT_CHARS = 100


def check_decoding(decoding: str) -> str:
    if decoding not in DECODINGS:
        raise UsageError(f"decoding is one of {', '.join(DECODINGS)}, got {decoding!r}")
    return decoding


def _literal(text: str) -> str:
    return '"' + text.replace("\\", "\\\\").replace('"', '\\"') + '"'


# a JSON string of printable ASCII without quote, backslash or bracket, starting with a letter or digit: text
# the strict parser accepts, a "[[" that only a point value can hold, no character split across byte tokens,
# and the punctuation before it always a word of its own (so the keys the grammar forces keep their tokens)
_TEXT = r'"\"" [A-Za-z0-9] [ !#-Z^-~]{0,%d} "\""'
POINT_START = "[["
_TEXT_CHARS = frozenset(chr(c) for c in range(0x20, 0x7f)) - set('"\\[]')
DRAFT_TOKENS = 8  # tokens a prompt-lookup draft proposes (greedy decoding only)
DRAFT_MATCH = 3  # the longest n-gram it matches


def answer_grammar(kind: str, image_size: int, options: PromptOptions) -> str:
    """The EBNF (xgrammar's dialect) of a compact JSON answer of `kind` ("plan", "step", "objects")."""
    number = " | ".join(_literal(str(n)) for n in range(image_size))
    rules = [f"number ::= {number}",
             'pair ::= "[" number "," number "]"',
             'points ::= "[" pair' + ' "," pair' * (N_VIEWS - 1) + ' "]"',
             "text ::= " + _TEXT % (TEXT_CHARS - 1),
             f'objects ::= "{{" (text ":" points ("," text ":" points){{0,{MAX_OBJECTS - 1}}})? "}}"']
    if kind == "plan":
        root = _literal('{"plan":[') + f' text ("," text){{0,{MAX_PLAN_STEPS - 1}}} ' + _literal("]}")
    elif kind == "objects":
        root = _literal('{"objects":') + " objects " + _literal("}")
    elif kind == "step":
        head = _literal('{"objects":') + " objects " + _literal(',"step":') if options.reason_objects \
            else _literal('{"step":')
        root = head + " text " + _literal(',"keypoint":') + " points " + _literal("}")
    else:
        raise ValueError(f"unknown answer kind {kind!r}")
    return "\n".join([f"root ::= {root}"] + rules)


def longest_answer(kind: str, image_size: int, options: PromptOptions) -> int:
    """Characters of the longest answer the grammar allows (a token is at least one character)."""
    text, far = "x" * TEXT_CHARS, [[image_size - 1] * 2] * N_VIEWS
    objects = {f"{n:x}".rjust(TEXT_CHARS, "x"): far for n in range(MAX_OBJECTS)}
    if kind == "plan":
        return len(prompts.round1_answer([text] * MAX_PLAN_STEPS))
    if kind == "objects":
        return len(prompts.objects_answer(objects))
    return len(prompts.round2_answer(objects, text, far, options))


@dataclass
class Answer:
    text: str  # the answer to parse: the generated text, its pixels the pointer's readout if there is one
    generated: str  # the text the model wrote (under grammar decoding with a pointer: the same as text)
    tokens: int  # tokens the model chose (forced text not counted)
    forwards: int = 0  # forward passes of the model (prefill included)
    # the pointer's spread (3, 2) of every point value, in text order (none without a pointer or views)
    spreads: tuple[torch.Tensor, ...] = ()

    def spread_by_key(self) -> dict[str, torch.Tensor]:
        """Each point value's spread under its key (an object's name, or "keypoint"); a repeated name keeps
        its last value's, as the parser keeps its last pixels. Empty where the keys and the spreads do not
        pair up (free text with a malformed point value)."""
        keys = prompts.point_keys(self.text)
        return dict(zip(keys, self.spreads)) if len(keys) == len(self.spreads) else {}


class Decoder:
    """Answers conversations with `model`; `decoding` "grammar" or "free"."""

    def __init__(self, model, encoder: Encoder, image_size: int, options: PromptOptions, decoding: str = "grammar",
                 max_new_tokens: int = 320, temperature: float = 0.7, top_p: float = 0.9,
                 draft_tokens: int = DRAFT_TOKENS):
        self.model, self.encoder, self.image_size, self.options = model, encoder, image_size, options
        self.draft_tokens = draft_tokens
        self.decoding = check_decoding(decoding)
        self.max_new_tokens, self.temperature, self.top_p = max_new_tokens, temperature, top_p
        self._grammars: dict[str, object] = {}
        self.pointer = isinstance(model, GroundedPlanner)

    @classmethod
    def for_config(cls, model, encoder: Encoder, config, decoding: str | None = None) -> "Decoder":
        """The decoder a PlannerConfig describes (`decoding`: overrides its own)."""
        return cls(model, encoder, config.image_size, config.prompt_options, decoding or config.decoding,
                   config.max_new_tokens, config.temperature, config.top_p)

    def _compiled(self, kind: str):
        import xgrammar

        if kind not in self._grammars:
            vocab = self.model.config.get_text_config().vocab_size
            info = xgrammar.TokenizerInfo.from_huggingface(self.encoder.tokenizer, vocab_size=vocab)
            grammar = answer_grammar(kind, self.image_size, self.options)
            self._grammars[kind] = xgrammar.GrammarCompiler(info).compile_grammar(grammar)
        return self._grammars[kind]

    def answer(self, conversation: Conversation, sample: bool = False, seed: int = 0) -> Answer:
        """The model's answer to a conversation's prompt (greedy, or sampled with `seed`)."""
        device = next(self.model.parameters()).device
        inputs = {k: v.to(device) for k, v in self.encoder.prompt_inputs(conversation).items()}
        with torch.random.fork_rng(devices=[device] if device.type == "cuda" else []), torch.no_grad():
            torch.manual_seed(seed)  # sampling draws from torch's generator: seeded here, restored after
            if self.decoding == "grammar":
                return self._constrained(conversation, inputs, sample)
            return self._free(conversation, inputs, sample)

    # --- free: transformers' generate, the pointer's readout written in afterwards
    def _free(self, conversation: Conversation, inputs: dict, sample: bool) -> Answer:
        settings = dict(do_sample=True, temperature=self.temperature, top_p=self.top_p) if sample \
            else dict(do_sample=False)
        out = self.model.generate(**inputs, max_new_tokens=self.max_new_tokens, pad_token_id=self.encoder.pad_id,
                                  eos_token_id=self.encoder.eos_id, **settings)
        new = out[0, inputs["input_ids"].shape[1]:]
        text = self.encoder.tokenizer.decode(new, skip_special_tokens=True)
        pointed, spreads = self._pointed(conversation, text)
        return Answer(pointed, text, int(len(new)), int(len(new)), spreads)

    def _pointed(self, conversation: Conversation, text: str) -> tuple[str, tuple[torch.Tensor, ...]]:
        """`text` with every point value replaced by the pointer's readout, and the readouts' spreads (a
        planner without one: unchanged, no spreads)."""
        if not self.pointer or conversation.images is None:
            return text, ()
        answered = Conversation(conversation.kind, conversation.prompt, text, conversation.images)
        batch = self.encoder.training_batch([answered])
        if len(batch["pointer_rows"]) == 0:
            return text, ()
        device = next(self.model.parameters()).device
        batch = {k: v.to(device) for k, v in batch.items()}
        model_inputs = {k: batch[k] for k in ("input_ids", "attention_mask", "mm_token_type_ids", "pixel_values",
                                              "image_grid_thw")}
        pixels, spread = self.model.point(batch["pointer_rows"], batch["pointer_tokens"], batch["pointer_images"],
                                          **model_inputs)
        return rewrite_points(text, list(pixels.cpu())), tuple(spread.cpu())

    # --- grammar: the constrained loop on the KV cache
    def _choose(self, logits: torch.Tensor, sample: bool) -> int:
        if not sample:
            return int(logits.argmax())
        probs = torch.softmax(logits / max(self.temperature, 1e-6), dim=-1)
        ordered, order = probs.sort(descending=True)
        keep = ordered.cumsum(0) - ordered < self.top_p  # the smallest set whose mass reaches top_p
        ordered = ordered * keep
        return int(order[torch.multinomial(ordered / ordered.sum(), 1)])

    def _token_classes(self) -> tuple[list[str], torch.Tensor, torch.Tensor]:
        """Each token's first character class (see `_char_class`), which tokens are digits, and which are
        special tokens other than the end of text (their names would pass for text: "<|image_pad|>"); also
        whether all of a token's characters may stand in a text string (`_text_tokens`, for drafts)."""
        if not hasattr(self, "_classes"):
            tokenizer, vocab = self.encoder.tokenizer, self.model.config.get_text_config().vocab_size
            pieces = [tokenizer.decode([i]) if i < len(tokenizer) else "" for i in range(vocab)]
            self._classes = [_char_class(p[0]) if p else "" for p in pieces]
            self._text_tokens = [bool(p) and all(c in _TEXT_CHARS for c in p) for p in pieces]
            self._digits = torch.tensor([p.isdigit() for p in pieces])
            self._special = torch.tensor([i >= len(tokenizer) for i in range(vocab)])
            self._special[[i for i in tokenizer.added_tokens_decoder if i < vocab and i != self.encoder.eos_id]] = True
        return self._classes, self._digits, self._special

    def _ends_a_word(self, matcher, forced: str, bitmask) -> bool:
        """Whether the text after `forced` must start a new pre-token (another character class), so that the
        answer's tokens up to there are the ones the tokenizer gives the whole answer."""
        import xgrammar

        classes, _, _ = self._token_classes()
        probe = matcher.fork()
        probe.accept_string(forced)
        last = _char_class(forced[-1])
        return all(classes[i] != last for i in torch.nonzero(self._allowed(probe, bitmask)).flatten().tolist())

    def _allowed(self, matcher, bitmask) -> torch.Tensor:
        """Which tokens the grammar allows next (a boolean per token of the vocabulary)."""
        import xgrammar

        matcher.fill_next_token_bitmask(bitmask)
        allowed = torch.ones(self.model.config.get_text_config().vocab_size)
        xgrammar.apply_token_bitmask_inplace(allowed[None], bitmask)
        return allowed > 0

    def _constrained(self, conversation: Conversation, inputs: dict, sample: bool) -> Answer:
        import xgrammar
        from transformers import DynamicCache

        tokenizer, vocab = self.encoder.tokenizer, self.model.config.get_text_config().vocab_size
        _, digit_tokens, special_tokens = (t if isinstance(t, list) else t.to(inputs["input_ids"].device)
                                           for t in self._token_classes())
        matcher = xgrammar.GrammarMatcher(self._compiled(conversation.kind))
        bitmask = xgrammar.allocate_token_bitmask(1, vocab)
        vlm = self.model.vlm if self.pointer else self.model
        points = self.pointer and conversation.images is not None
        cache, prompt_length = DynamicCache(), inputs["input_ids"].shape[1]
        vlm.model.rope_deltas = None  # a text-only prompt must not decode at an earlier prompt's M-RoPE offset
        # the answer's forced opening ('{"objects') rides on the prompt's forward
        text = self._jump_forward(matcher, bitmask, "")
        head = tokenizer(text, add_special_tokens=False)["input_ids"] if text else []
        prefill = _appended(inputs, head)
        if points:
            out, grids = self.model.prefill(prefill, **{_CACHE: cache})
        else:
            out = vlm(**prefill, use_cache=True, **{_CACHE: cache})
        state = {"out": out, "fed": head, "forwards": 1}  # fed: the answer's tokens in the cache

        def feed(ids: list[int]) -> None:
            """Put `ids` (the answer's tokens) in the cache: crop to the prefix it shares with them, feed the rest."""
            fed = state["fed"]
            keep = next((i for i, (a, b) in enumerate(zip(fed, ids)) if a != b), min(len(fed), len(ids)))
            surplus = cache.get_seq_length() - (prompt_length + keep)
            if surplus > 0:
                cache.crop(-surplus)  # a negative count removes tokens, in transformers 4.x and 5.x alike
            new = torch.tensor([ids[keep:]], device=inputs["input_ids"].device)
            state["out"] = vlm(input_ids=new, use_cache=True, output_hidden_states=points, **{_CACHE: cache})
            state["fed"], state["forwards"] = list(ids), state["forwards"] + 1

        def feed_text() -> None:  # the answer so far in the tokenization training used
            feed(tokenizer(text, add_special_tokens=False)["input_ids"])

        chosen, closing_point, spreads = 0, False, []
        prompt_ids = inputs["input_ids"][0].tolist()
        verified = None  # the logits after the last accepted draft token, computed by the verifying forward
        budget = longest_answer(conversation.kind, self.image_size, self.options) + 1
        while chosen < budget:
            logits = (state["out"].logits[0, -1] if verified is None else verified).float()
            verified = None
            token = self._masked_choice(logits, matcher, bitmask, special_tokens, digit_tokens if closing_point else None,
                                        sample)
            chosen, closing_point = chosen + 1, False
            if not matcher.accept_token(token):
                raise RuntimeError(f"the grammar refused its own token {token}")  # xgrammar's contract
            if matcher.is_terminated():
                break
            text += tokenizer.decode([token])
            forced = self._jump_forward(matcher, bitmask, text)
            text += forced
            if not forced and not (points and text.endswith(POINT_START)):
                draft = [] if sample else self._draft(prompt_ids, state["fed"] + [token], text, conversation.prompt)
                feed(state["fed"] + [token] + draft)
                if not draft:
                    continue
                # greedy verification: a draft token stays while it is what the model would have chosen
                rows, accepted = state["out"].logits[0, -len(draft) - 1:], 0
                for d in draft[:budget - chosen]:
                    if self._masked_choice(rows[accepted].float(), matcher, bitmask, special_tokens, None, False) != d:
                        break
                    matcher.accept_token(d)
                    chosen, accepted, text = chosen + 1, accepted + 1, text + tokenizer.decode([d])
                    forced = self._jump_forward(matcher, bitmask, text)
                    if forced or matcher.is_terminated():
                        break
                unused = len(draft) - accepted
                if unused:
                    cache.crop(-unused)
                    state["fed"] = state["fed"][:-unused]
                if matcher.is_terminated():
                    break
                if not forced:
                    verified = rows[accepted]
                    continue
                text += forced
            feed_text()
            if points and text.endswith(POINT_START):
                pixels, spread = self.model.read_point(state["out"].hidden_states[-1][0, -1], grids)
                spreads.append(spread.cpu())
                digits = rewrite_points("[[0,0],[0,0],[0,0]]", [pixels])[2:-2]  # "u,v],[u,v],[u,v"
                if not matcher.accept_string(digits):  # the readout stays inside the view, so the grammar takes it
                    raise RuntimeError(f"the grammar refused the pointer's pixels {digits!r} after {text!r}")
                text += digits
                ending = self._forced_ending(matcher, bitmask)
                if ending is not None:  # the keypoint closes the answer: nothing left for the model to choose
                    text += ending
                    break
                feed_text()
                closing_point = True
        return Answer(text, text, chosen, state["forwards"], tuple(spreads))

    def _masked_choice(self, logits, matcher, bitmask, special_tokens, banned, sample: bool) -> int:
        """The next token under the grammar's mask (special tokens and `banned` ones masked too)."""
        import xgrammar

        matcher.fill_next_token_bitmask(bitmask)
        xgrammar.apply_token_bitmask_inplace(logits[None], bitmask.to(logits.device))
        logits[special_tokens] = float("-inf")
        if banned is not None:
            logits[banned] = float("-inf")
        return self._choose(logits, sample)

    def _jump_forward(self, matcher, bitmask, text: str) -> str:
        """The text the grammar forces after `text`, accepted, as far as the answer's tokenization stays the
        tokenizer's own: all of it where what follows must start a new pre-token, else up to the start of its
        last pre-token (the model writes the rest token by token: it may merge with what comes next)."""
        forced = matcher.find_jump_forward_string()
        if forced and not self._ends_a_word(matcher, forced, bitmask):
            pre_tokenizer = self.encoder.tokenizer.backend_tokenizer.pre_tokenizer
            pieces = pre_tokenizer.pre_tokenize_str(text + forced) if pre_tokenizer is not None else []
            forced = forced[:max(0, pieces[-1][1][0] - len(text))] if pieces else ""
        if forced:
            matcher.accept_string(forced)
        return forced

    def _forced_ending(self, matcher, bitmask) -> str | None:
        """After a point value's digits: the text that must close the answer (accepted), where the grammar
        allows nothing else up to the end of text; None where the model still has a choice."""
        probe = matcher.fork()
        if not probe.accept_string("]]"):
            return None
        rest = probe.find_jump_forward_string()
        probe.accept_string(rest)
        ending = "]]" + rest
        allowed = self._allowed(probe, bitmask)
        if not (allowed[self.encoder.eos_id] and int(allowed.sum()) == 1):
            return None
        matcher.accept_string(ending)
        return ending

    def _draft(self, prompt: list[int], answer: list[int], text: str, prompt_text: str) -> list[int]:
        """Prompt lookup: the tokens that followed the latest earlier occurrence of the last DRAFT_MATCH (down
        to one) tokens of prompt + answer - a step instruction or an object name copied from the prompt's task
        and plan - up to DRAFT_TOKENS of them, stopping before any token that is not free text. Where no
        tokens match, the word the answer is in the middle of, looked up in the prompt's text (`_word_draft`)."""
        if self.draft_tokens == 0:
            return []
        context = prompt + answer
        ids = torch.tensor(context)
        for n in range(min(DRAFT_MATCH, len(context) - 1), 0, -1):
            windows = ids.unfold(0, n, 1)[:-1]  # every earlier n-gram (the last one is the context's own end)
            hits = torch.nonzero((windows == ids[-n:]).all(1)).flatten()
            if len(hits):
                start = int(hits[-1]) + n
                return self._text_only(context[start:start + self.draft_tokens])
        return self._word_draft(answer, text, prompt_text)

    def _word_draft(self, answer: list[int], text: str, prompt_text: str) -> list[int]:
        """A name begun without the space the prompt writes before it ('"b' of ' button', other tokens than
        the prompt's): the prompt's text after its first word that starts with the answer's last letters (the
        task names its objects first), tokenized with the answer; the tokens past the answer's own, where its
        tokens stay the same."""
        word = re.search(r"[A-Za-z]+$", text)
        hit = re.search(r"(?<![A-Za-z])" + word.group(), prompt_text) if word else None
        if hit is None:
            return []
        after = prompt_text[hit.end():hit.end() + TEXT_CHARS]
        after = after[:next((i for i, c in enumerate(after) if c not in _TEXT_CHARS), len(after))]
        ids = self.encoder.tokenizer(text + after, add_special_tokens=False)["input_ids"]
        if ids[:len(answer)] != answer:
            return []
        return self._text_only(ids[len(answer):len(answer) + self.draft_tokens])

    def _text_only(self, tokens: list[int]) -> list[int]:
        """`tokens` up to the first that is not free text (a special token, a quote, a bracket)."""
        classes, _, special = self._token_classes()
        draft = []
        for t in tokens:
            if t >= len(classes) or special[t] or not self._text_tokens[t]:
                break
            draft.append(t)
        return draft


def _appended(inputs: dict, ids: list[int]) -> dict:
    """Prompt inputs with answer tokens `ids` after the prompt."""
    if not ids:
        return inputs
    new = torch.tensor([ids], device=inputs["input_ids"].device)
    out = dict(inputs)
    out["input_ids"] = torch.cat([inputs["input_ids"], new], 1)
    for key in ("attention_mask", "mm_token_type_ids"):
        if key in inputs:
            fill = torch.full_like(new, 1 if key == "attention_mask" else 0, dtype=inputs[key].dtype)
            out[key] = torch.cat([inputs[key], fill], 1)
    return out


def _char_class(char: str) -> str:
    """The character classes between which the byte-level pre-tokenizer always splits."""
    return "N" if char.isdigit() else "L" if char.isalpha() else "S" if char.isspace() else "P"


def _cache_keyword() -> str:
    """The KV cache's keyword of a causal LM's forward: `cache` since transformers 5.x, `past_key_values` before."""
    import inspect

    from transformers import Qwen2_5_VLForConditionalGeneration

    return "cache" if "cache" in inspect.signature(Qwen2_5_VLForConditionalGeneration.forward).parameters \
        else "past_key_values"


_CACHE = _cache_keyword()
