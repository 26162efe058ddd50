"""The planner's vision-language model: Qwen2.5-VL with its processor, pretrained (a Hugging Face id or a
local folder) or tiny (a small configuration of the same class, randomly initialised, with a byte-level
BPE tokenizer trained here on the project's own text and Qwen's special tokens and chat template), and
how it is fine-tuned: LoRA on the language model's linear layers and, by the vision mode, on the vision
tower's (`lora`, the paper's), the whole tower trained (`full`) or the tower frozen (`frozen`), the merger
frozen in every mode (pretrained weights); or every weight (the tiny model: LoRA over random weights learns
little).

Saved layout (`save_planner`): the processor files, and either the whole model (save_pretrained) or the
peft adapter (adapter_config.json + adapter_model.safetensors, naming the base model; the vision tower's
adapters among them under `lora`) plus, under `full`, the trained vision tower in `vision_tower.safetensors`.
"""

from __future__ import annotations

import contextlib
import re
from pathlib import Path

import torch
from safetensors import SafetensorError
from safetensors.torch import load_file, save_file
from tokenizers import Tokenizer, decoders, models, pre_tokenizers, trainers

from ..errors import ClapError, CorruptDataError, UsageError
from ..validation import check_finite_weights, check_no_custom_code, check_weights_fit

TINY = "tiny"
PAD, EOS = "<|endoftext|>", "<|im_end|>"
# Qwen2.5-VL's special tokens, in Qwen's order (their ids differ in the tiny vocabulary)
SPECIAL_TOKENS = [PAD, "<|im_start|>", EOS, "<|object_ref_start|>", "<|object_ref_end|>", "<|box_start|>",
                  "<|box_end|>", "<|quad_start|>", "<|quad_end|>", "<|vision_start|>", "<|vision_end|>",
                  "<|vision_pad|>", "<|image_pad|>", "<|video_pad|>"]
# Qwen2-VL / Qwen2.5-VL's chat template (as shipped with Qwen/Qwen2.5-VL-3B-Instruct)
QWEN_CHAT_TEMPLATE = (
    "{% set image_count = namespace(value=0) %}{% set video_count = namespace(value=0) %}"
    "{% for message in messages %}{% if loop.first and message['role'] != 'system' %}<|im_start|>system\n"
    "You are a helpful assistant.<|im_end|>\n{% endif %}<|im_start|>{{ message['role'] }}\n"
    "{% if message['content'] is string %}{{ message['content'] }}<|im_end|>\n{% else %}"
    "{% for content in message['content'] %}"
    "{% if content['type'] == 'image' or 'image' in content or 'image_url' in content %}"
    "{% set image_count.value = image_count.value + 1 %}{% if add_vision_id %}Picture {{ image_count.value }}: "
    "{% endif %}<|vision_start|><|image_pad|><|vision_end|>"
    "{% elif content['type'] == 'video' or 'video' in content %}{% set video_count.value = video_count.value + 1 %}"
    "{% if add_vision_id %}Video {{ video_count.value }}: {% endif %}<|vision_start|><|video_pad|><|vision_end|>"
    "{% elif 'text' in content %}{{ content['text'] }}{% endif %}{% endfor %}<|im_end|>\n{% endif %}{% endfor %}"
    "{% if add_generation_prompt %}<|im_start|>assistant\n{% endif %}")
TINY_VOCAB = 2048
MERGED_PX = 28  # the side of the image an LM token covers in Qwen2.5-VL: 14 px patches merged 2 x 2
IGNORE = -100  # a label the loss skips (the prompt's and the padding's)
VISION_TOWER_FILE = "vision_tower.safetensors"
WHOLE_WEIGHTS = "model.safetensors"  # a planner saved whole (save_pretrained of the tiny model)
# the layers a whole planner's config.json may give (each is built before its weights can be checked): far past
# Qwen2.5-VL-72B's 80 language and 32 vision layers
LAYER_COUNTS, MAX_LAYERS = (("text_config", "num_hidden_layers"), ("vision_config", "depth")), 1024
# The language model's projections (not the vision blocks', which reuse the MLP names)
LLM_LORA_TARGETS = r".*language_model\.layers\.\d+\.(self_attn\.(q|k|v|o)_proj|mlp\.(gate|up|down)_proj)"
# The vision blocks' linear layers (attention qkv and output, MLP); the merger's and the patch embedding are not
VISION_LORA_TARGETS = r".*visual\.blocks\.\d+\.(attn\.(qkv|proj)|mlp\.(gate|up|down)_proj)"
# How a pretrained model's vision tower is fine-tuned (its merger stays frozen in every mode). `lora`, the
# paper's: Table 6's "Freeze ViT: False, Freeze Aligner: True" are ms-swift's flags, and under ms-swift's LoRA
# training freeze_vit false puts adapters on the ViT's linear layers (full ViT training under LoRA needs a
# custom tuner); training the whole 632 M-parameter tower at LoRA's lr 3e-4 risks the pretrained grounding.
VISION_MODES = ("lora", "full", "frozen")


def tiny_corpus() -> list[str]:
    """The text the tiny tokenizer learns its merges from, training-level text only (the clean protocol): the 31
    training variations' instructions and plan steps, the object library's names, the prompts' words, JSON
    punctuation and the digits. A test level's new words reach the model through the byte-level fallback."""
    from ..tasks.object_library import corpus_names
    from ..tasks.training_objects import training_texts
    from .prompts import prompt_vocabulary

    return [*prompt_vocabulary(), *training_texts(), *corpus_names(), '{"":[[0,1],[2,3]],"":""}', "0123456789"]


def tokenizer_sources() -> dict:
    """What `tiny_corpus` reads, as every tiny planner's run folder records it."""
    from ..tasks.levels import TRAIN
    from ..tasks.object_library import corpus_names

    return {"variations": list(TRAIN), "object_library_names": corpus_names(), "prompt_words": True}


# the tiny tokenizer's spaces: merged into the word after them (byte-level BPE's way: ' olive' and 'olive', as in
# the library's ["olive cup"], are two tokens) or apart, one token each (a word is one token wherever it stands)
TOKENIZER_SPACES = ("merged", "apart")


def train_tiny_tokenizer(vocab_size: int = TINY_VOCAB, spaces: str = "merged"):
    """A byte-level BPE with digits one per token (pixel numbers stay compositional), spaces as `spaces` says
    (TOKENIZER_SPACES) and Qwen's special tokens, as a transformers fast tokenizer."""
    from transformers import PreTrainedTokenizerFast

    tok = Tokenizer(models.BPE())
    apart = [pre_tokenizers.Split(" ", behavior="isolated")] if spaces == "apart" else []
    tok.pre_tokenizer = pre_tokenizers.Sequence([pre_tokenizers.Digits(individual_digits=True), *apart,
                                                 pre_tokenizers.ByteLevel(add_prefix_space=False, use_regex=True)])
    tok.decoder = decoders.ByteLevel()
    trainer = trainers.BpeTrainer(vocab_size=vocab_size, special_tokens=SPECIAL_TOKENS, show_progress=False,
                                  initial_alphabet=pre_tokenizers.ByteLevel.alphabet())
    tok.train_from_iterator(tiny_corpus(), trainer)
    return PreTrainedTokenizerFast(tokenizer_object=tok, eos_token=EOS, pad_token=PAD, unk_token=None,
                                   additional_special_tokens=SPECIAL_TOKENS[3:], chat_template=QWEN_CHAT_TEMPLATE,
                                   model_max_length=4096, padding_side="right")


def make_processor(tokenizer, image_size: int, patch_size: int = 14):
    """Qwen2.5-VL's processor; images of image_size x image_size pass unresized (a multiple of 28), cut into
    patch_size px patches merged MERGED_PX / patch_size to a side (Qwen's: 14 px, 2 x 2)."""
    from transformers import Qwen2_5_VLProcessor, Qwen2VLImageProcessor, Qwen2VLVideoProcessor

    pixels = image_size * image_size
    image_processor = Qwen2VLImageProcessor(min_pixels=pixels, max_pixels=pixels, patch_size=patch_size,
                                            merge_size=MERGED_PX // patch_size)
    return Qwen2_5_VLProcessor(image_processor=image_processor,
                               tokenizer=tokenizer, video_processor=Qwen2VLVideoProcessor(),
                               chat_template=QWEN_CHAT_TEMPLATE)


def tiny_model_config(tokenizer, image_size: int = 224, patch_size: int = 14):
    """Qwen2.5-VL's architecture at toy size: a 2-layer, 128-wide language model over a 2-block vision tower
    whose attention window is the whole view (what the pointer head's patch order needs). patch_size 7 merges
    4 x 4 patches into a token: the language model reads as many tokens a view as with Qwen's 14 px patches,
    while the pointer reads a grid twice as fine."""
    from transformers import Qwen2_5_VLConfig

    ids = {t: tokenizer.convert_tokens_to_ids(t) for t in SPECIAL_TOKENS}
    text = dict(vocab_size=len(tokenizer), hidden_size=128, intermediate_size=384, num_hidden_layers=2,
                num_attention_heads=4, num_key_value_heads=2, max_position_embeddings=4096,
                rope_parameters={"rope_type": "default", "rope_theta": 10000.0, "mrope_section": [4, 6, 6]},
                bos_token_id=ids[PAD], eos_token_id=ids[EOS], pad_token_id=ids[PAD], tie_word_embeddings=False)
    vision = dict(depth=2, hidden_size=64, intermediate_size=128, num_heads=2, out_hidden_size=128,
                  fullatt_block_indexes=[1], window_size=image_size, patch_size=patch_size,
                  spatial_merge_size=MERGED_PX // patch_size,
                  temporal_patch_size=2)
    return Qwen2_5_VLConfig(text_config=text, vision_config=vision, image_token_id=ids["<|image_pad|>"],
                            video_token_id=ids["<|video_pad|>"], vision_start_token_id=ids["<|vision_start|>"],
                            vision_end_token_id=ids["<|vision_end|>"], bos_token_id=ids[PAD],
                            eos_token_id=ids[EOS], pad_token_id=ids[PAD], tie_word_embeddings=False)


def qwen25_vl_3b_config(tokenizer=None):
    """Qwen2.5-VL-3B-Instruct's architecture (the hyper-parameters of its published config.json), to measure
    the paper's model where the hub is out of reach; with `tokenizer` (the tiny one), its special-token ids
    (the vocabulary stays Qwen's 151,936)."""
    from transformers import Qwen2_5_VLConfig

    text = dict(vocab_size=151936, hidden_size=2048, intermediate_size=11008, num_hidden_layers=36,
                num_attention_heads=16, num_key_value_heads=2, max_position_embeddings=128000, tie_word_embeddings=True,
                rope_parameters={"rope_type": "default", "rope_theta": 1000000.0, "mrope_section": [16, 24, 24]})
    vision = dict(depth=32, hidden_size=1280, intermediate_size=3420, num_heads=16, out_hidden_size=2048,
                  fullatt_block_indexes=[7, 15, 23, 31], window_size=112, patch_size=14, spatial_merge_size=2,
                  temporal_patch_size=2)
    ids = {}
    if tokenizer is not None:
        token = {t: tokenizer.convert_tokens_to_ids(t) for t in SPECIAL_TOKENS}
        ids = dict(image_token_id=token["<|image_pad|>"], video_token_id=token["<|video_pad|>"],
                   vision_start_token_id=token["<|vision_start|>"], vision_end_token_id=token["<|vision_end|>"],
                   bos_token_id=token[PAD], eos_token_id=token[EOS], pad_token_id=token[PAD])
        text |= {k: ids[k] for k in ("bos_token_id", "eos_token_id", "pad_token_id")}
    return Qwen2_5_VLConfig(text_config=text, vision_config=vision, tie_word_embeddings=True, **ids)


def tiny_processor(image_size: int, patch_size: int = 14, spaces: str = "merged"):
    return make_processor(train_tiny_tokenizer(spaces=spaces), image_size, patch_size)


def build_tiny(processor, seed: int = 0, image_size: int = 224, pointer: bool = False, pointer_weight: float = 1.0,
               pointer_offsets: bool = False):
    """The tiny model for `processor`'s vocabulary, view size and patch size, randomly initialised from `seed`; with
    `pointer`, wrapped with the pointer head (clap_core.planner.pointer), with its offset refinement if
    `pointer_offsets`."""
    from transformers import Qwen2_5_VLForConditionalGeneration

    from .pointer import GroundedPlanner

    config = tiny_model_config(processor.tokenizer, image_size, processor.image_processor.patch_size)
    with torch.random.fork_rng(devices=[]):
        torch.manual_seed(seed)
        model = Qwen2_5_VLForConditionalGeneration(config)
        if pointer:
            model = GroundedPlanner(model, pointer_weight=pointer_weight, offsets=pointer_offsets)
    model.generation_config.pad_token_id = config.pad_token_id
    model.generation_config.eos_token_id = config.eos_token_id
    return model


def answer_only(inputs: dict) -> tuple[dict, torch.Tensor]:
    """Model inputs (with `labels`) -> the inputs that make the model compute logits at the answer positions
    only (`logits_to_keep`: the positions whose next token is an answer token; the whole sequence's logits
    cost 0.6 GB a sample on the 3B model) and no loss, and the answer tokens those logits predict."""
    labels = inputs["labels"]
    keep = torch.zeros_like(labels, dtype=torch.bool)
    keep[:, :-1] = labels[:, 1:] != IGNORE
    return {k: v for k, v in inputs.items() if k != "labels"} | {"logits_to_keep": keep}, labels[:, 1:][keep[:, :-1]]


def answer_loss(logits: torch.Tensor, targets: torch.Tensor) -> torch.Tensor:
    """The mean cross-entropy over the answer tokens (transformers' causal-LM loss, on the kept logits); zero,
    still in the graph, for a batch whose answers all train the pointer only."""
    if targets.numel() == 0:
        return logits.float().sum() * 0
    return torch.nn.functional.cross_entropy(logits.float(), targets)


def _loading(name: str, what: str):
    hint = "" if Path(name).exists() else " (not a local folder, and no Hugging Face model of that id could be loaded)"
    return f"cannot load the planner {what} {name!r}{hint}"


def load_processor(name: str, image_size: int):
    """The processor of a Hugging Face id or local folder, set to pass image_size views unresized."""
    from transformers import AutoProcessor

    check_no_custom_code(name, "planner processor")
    try:
        processor = AutoProcessor.from_pretrained(name, trust_remote_code=False)
    except (OSError, ValueError) as e:
        raise UsageError(f"{_loading(name, 'processor')}: {str(e).splitlines()[0]}") from None
    pixels = image_size * image_size
    processor.image_processor.size = {"shortest_edge": pixels, "longest_edge": pixels}
    return processor


def load_pretrained(name: str, dtype: torch.dtype = torch.float32):
    """The model of a Hugging Face id or a local folder (float32 by default: the master weights of
    mixed-precision training)."""
    from transformers import Qwen2_5_VLForConditionalGeneration

    check_no_custom_code(name, "planner model")
    try:
        return Qwen2_5_VLForConditionalGeneration.from_pretrained(name, dtype=dtype)
    except (OSError, ValueError) as e:
        raise UsageError(f"{_loading(name, 'model')}: {str(e).splitlines()[0]}") from None


def vision_tower(model) -> torch.nn.Module:
    """The vision transformer (patch embedding, blocks, merger) of a plain or peft-wrapped model."""
    base = model.get_base_model() if hasattr(model, "get_base_model") else model
    return base.model.visual


def lora_targets(vision: str) -> str:
    """The regular expression of the module names LoRA adapts under a vision mode."""
    return f"({LLM_LORA_TARGETS})|({VISION_LORA_TARGETS})" if vision == "lora" else LLM_LORA_TARGETS


def add_lora(model, rank: int, alpha: int, vision: str = "lora"):
    """The paper's fine-tuning: LoRA adapters on the language model's projections and (vision `lora`) the
    vision blocks' linear layers; `full` trains the vision tower's patch embedding and blocks whole; the
    merger (and every base weight but those) frozen."""
    from peft import LoraConfig, get_peft_model

    config = LoraConfig(r=rank, lora_alpha=alpha, lora_dropout=0.0, target_modules=lora_targets(vision))
    model = get_peft_model(model, config)
    set_vision_trainable(model, vision)
    return model


def set_vision_trainable(model, vision: str) -> None:
    """Under `full`, the vision tower's base weights but the merger's train; otherwise none do (its LoRA
    adapters, under `lora`, are peft's to train)."""
    for name, p in vision_tower(model).named_parameters():
        if "lora_" not in name:
            p.requires_grad_(vision == "full" and not name.startswith("merger."))


def trained_vision_state(model) -> dict[str, torch.Tensor]:
    """The vision tower's base weights that `full` fine-tuning trains (all but the frozen merger)."""
    return {name: p.detach().cpu().contiguous() for name, p in vision_tower(model).named_parameters()
            if not name.startswith("merger.")}


def save_planner(model, processor, directory: Path) -> None:
    directory = Path(directory)
    directory.mkdir(parents=True, exist_ok=True)
    model.save_pretrained(directory)
    if hasattr(model, "peft_config") and any(p.requires_grad for name, p in vision_tower(model).named_parameters()
                                             if "lora_" not in name):  # vision full
        save_file(trained_vision_state(model), directory / VISION_TOWER_FILE)
    processor.save_pretrained(directory)


def load_planner(directory: Path, base: str | None, trainable: bool = False, vision: str = "lora",
                 dtype: torch.dtype = torch.float32):
    """The model `save_planner` wrote. `base`: the pretrained model the adapter was trained on (None: the
    folder holds a whole model); its trained vision tower, where the folder has one, is loaded over the
    base's. `trainable`: adapters (and, under vision `full`, the tower) left trainable, for resuming."""
    from peft import PeftModel

    from .pointer import GroundedPlanner, has_pointer

    directory = Path(directory)
    check_no_custom_code(directory, "planner")  # before the damaged-checkpoint handler below, which would hide it
    model = load_pretrained(base, dtype) if base is not None else None  # a missing base is its own error
    try:
        if base is None:
            model = _load_whole(directory, dtype)
            if has_pointer(directory):
                model = GroundedPlanner.from_pretrained(directory, model).to(dtype)
        else:
            if (directory / VISION_TOWER_FILE).is_file():
                missing = vision_tower(model).load_state_dict(load_file(directory / VISION_TOWER_FILE),
                                                              strict=False).missing_keys
                if any(not key.startswith("merger.") for key in missing):
                    raise ClapError(f"{directory / VISION_TOWER_FILE} lacks vision tower weights: {missing[:3]}")
            elif trainable and vision == "full":
                raise ClapError(f"{directory} holds no trained vision tower ({VISION_TOWER_FILE}) to resume vision "
                                "full from")
            model = PeftModel.from_pretrained(model, directory, is_trainable=trainable)
    except UsageError:  # a config refused with its own line (a ValueError too)
        raise
    except (OSError, ValueError, RuntimeError, KeyError, SafetensorError) as e:
        why = str(e).strip().splitlines()[0][:200] if str(e).strip() else ""
        raise CorruptDataError(f"{directory} holds a damaged or incomplete planner checkpoint ({type(e).__name__}: {why})") from None
    check_finite_weights(model, directory)
    if trainable and base is not None:  # a whole model (the tiny one) trains every weight as loaded
        set_vision_trainable(model, vision)
    return model


@contextlib.contextmanager
def _quiet_transformers():
    """transformers' progress bar and loading report (a table of warnings about the same tensors as the check
    after it) would break into the command's own output."""
    from transformers.utils import logging as hf_logging

    verbosity, bar = hf_logging.get_verbosity(), hf_logging.is_progress_bar_enabled()
    hf_logging.set_verbosity_error()
    hf_logging.disable_progress_bar()
    try:
        yield
    finally:
        hf_logging.set_verbosity(verbosity)
        if bar:
            hf_logging.enable_progress_bar()


def _load_whole(directory: Path, dtype: torch.dtype):
    """A planner saved whole (the tiny model), loaded as strictly as the actor: its config.json typed (by
    transformers' own checks) with its layer counts bounded, the model it describes laid out on the meta device
    against model.safetensors before anything is allocated, and no tensor missing or extra (transformers would
    initialise a missing one at random, and say so only in a warning)."""
    from huggingface_hub.errors import StrictDataclassError
    from transformers import AutoConfig, Qwen2_5_VLForConditionalGeneration

    path, weights = directory / "config.json", directory / WHOLE_WEIGHTS
    try:
        config = AutoConfig.from_pretrained(directory, trust_remote_code=False)
    except (OSError, ValueError, StrictDataclassError) as e:
        raise CorruptDataError(f"{path} is not a valid model config ({' '.join(str(e).split())[:200]})") from None
    if config.model_type != "qwen2_5_vl":
        raise CorruptDataError(f"{path} describes a {config.model_type!r} model, not the planner's Qwen2.5-VL")
    for part, field in LAYER_COUNTS:
        count = getattr(getattr(config, part), field)
        if not 1 <= count <= MAX_LAYERS:
            raise CorruptDataError(f"{path}: {part}.{field} must lie in 1..{MAX_LAYERS}, got {count}")
    with torch.device("meta"):
        check_weights_fit(weights, Qwen2_5_VLForConditionalGeneration._from_config(config), by_name=False)
    with _quiet_transformers():
        model, info = Qwen2_5_VLForConditionalGeneration.from_pretrained(directory, dtype=dtype,
                                                                         output_loading_info=True)
    problems = [f"{len(keys)} {what} (first {sorted(keys)[0]})" for what, keys in (
        ("tensors missing", info["missing_keys"]), ("tensors the model has not", info["unexpected_keys"])) if keys]
    if problems:
        raise CorruptDataError(f"{weights} does not fit the model its config.json describes: {'; '.join(problems)}")
    return model


def lora_target_names(model, vision: str = "lora") -> list[str]:
    """The module names LoRA adapts under a vision mode (for counting and tests)."""
    return [name for name, _ in model.named_modules() if re.fullmatch(lora_targets(vision), name)]
