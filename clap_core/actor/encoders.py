"""What turns views and words into tokens for the multi-view transformer.

- `PretrainedViewEncoder` (CLAP): SigLIP's vision tower on the RGB views, DINOv2 on the depth views (as three
  channels), their patch features concatenated and projected, plus a 3D position embedding from each patch's
  xyz (the paper's appendix ablates the inputs: RGB only, RGB + depth, + the 3D position embedding). The two have different patch sizes (SigLIP 16, DINOv2 14); each sees its input resized to
  grid x its own patch size (224 px views, grid 14: SigLIP 224 px, DINOv2 196 px), so both give the same
  grid of tokens; position embeddings are interpolated wherever that size differs from the encoder's own.
- `ScratchViewEncoder` (RVT-2, and CLAP's "without pretrained encoder" ablation): a patchify convolution of
  the raw channels RGB, depth, xyz and pixel coordinates.
- `TextEncoder`: the step instruction's token features from SigLIP's text tower (CLAP: SigLIP was trained
  contrastively on both, so image and text tokens come from one aligned model), or from CLIP's text model
  (RVT-2 used CLIP's 77 token features).

Every Hugging Face model is given as an id, a local folder (what save_pretrained wrote, with its tokenizer)
or "tiny": a small random configuration of the same class with a byte-level tokenizer, for tests and CPU
runs (no weights can be downloaded here).
"""

from __future__ import annotations

import logging
from pathlib import Path

import torch
import torch.nn.functional as F
from torch import nn
from transformers import (AutoTokenizer, CLIPTextConfig, CLIPTextModel, Dinov2Config, Dinov2Model,
                          PreTrainedTokenizerFast, SiglipConfig, SiglipModel)

from ..errors import UsageError
from ..geometry import ViewGeometry
from ..validation import check_no_custom_code

TINY = "tiny"
PAPER_SIGLIP = "google/siglip-base-patch16-224"  # hidden 768, 12 layers, patch 16
PAPER_DINOV2 = "facebook/dinov2-base"  # hidden 768, 12 layers, patch 14
PAPER_CLIP = "openai/clip-vit-base-patch32"  # its text model: width 512, 12 layers, 77 tokens, as CLIP RN50's
IMAGENET_MEAN, IMAGENET_STD = (0.485, 0.456, 0.406), (0.229, 0.224, 0.225)  # DINOv2's preprocessing
PAD, EOS = "<pad>", "</s>"


def byte_tokenizer(max_length: int) -> PreTrainedTokenizerFast:
    """A byte-level tokenizer that needs no training: 256 byte tokens, then pad and end-of-text."""
    from tokenizers import Tokenizer, decoders, models, pre_tokenizers, processors

    alphabet = pre_tokenizers.ByteLevel.alphabet()
    vocab = {token: i for i, token in enumerate(sorted(alphabet))} | {PAD: 256, EOS: 257}
    tokenizer = Tokenizer(models.BPE(vocab=vocab, merges=[]))
    tokenizer.pre_tokenizer = pre_tokenizers.ByteLevel(add_prefix_space=False, use_regex=False)
    tokenizer.decoder = decoders.ByteLevel()
    tokenizer.post_processor = processors.TemplateProcessing(single=f"$A {EOS}", special_tokens=[(EOS, 257)])
    return PreTrainedTokenizerFast(tokenizer_object=tokenizer, pad_token=PAD, eos_token=EOS,
                                   model_max_length=max_length)


def tiny_siglip(text_length: int, image_size: int) -> SiglipModel:
    text = dict(vocab_size=258, hidden_size=64, intermediate_size=128, num_hidden_layers=2, num_attention_heads=4,
                max_position_embeddings=text_length, pad_token_id=256, eos_token_id=257, bos_token_id=257)
    vision = dict(hidden_size=64, intermediate_size=128, num_hidden_layers=2, num_attention_heads=4,
                  image_size=image_size, patch_size=16)
    return SiglipModel(SiglipConfig(text_config=text, vision_config=vision))


def tiny_dinov2(image_size: int) -> Dinov2Model:
    return Dinov2Model(Dinov2Config(hidden_size=64, num_hidden_layers=2, num_attention_heads=4, mlp_ratio=2,
                                    image_size=image_size, patch_size=14))


def tiny_clip_text(text_length: int) -> CLIPTextModel:
    return CLIPTextModel(CLIPTextConfig(vocab_size=258, hidden_size=64, intermediate_size=128, num_hidden_layers=2,
                                        num_attention_heads=4, max_position_embeddings=text_length,
                                        pad_token_id=256, bos_token_id=257, eos_token_id=257))


class _ClassDefaultsTokenCheck(logging.Filter):
    """save_pretrained diffs a config against its class's defaults, and SiglipTextConfig's defaults fail
    transformers' own token-id check (bos 49406 in a vocabulary of 32000): that warning is about the default
    config, never about the one saved, so it is dropped while saving."""

    def filter(self, record: logging.LogRecord) -> bool:
        return "must be `None` or an integer within the vocabulary" not in record.getMessage()


def save_hf_config(hf_config, folder: Path) -> None:
    quiet = _ClassDefaultsTokenCheck()
    logger = logging.getLogger("transformers.configuration_utils")
    logger.addFilter(quiet)
    try:
        hf_config.save_pretrained(folder)
    finally:
        logger.removeFilter(quiet)


def load_hf(cls, source: str | Path, weights: bool, tiny):
    """`cls` from an id or folder (with its weights, or only its config: a checkpoint of ours brings the
    weights), or `tiny()` for "tiny"."""
    if str(source) == TINY:
        return tiny()
    check_no_custom_code(source, cls.__name__)
    try:
        if weights:
            return cls.from_pretrained(source)
        return cls(cls.config_class.from_pretrained(source))
    except OSError as e:
        raise UsageError(f"cannot load {cls.__name__} from {source!r} (a Hugging Face id that can be downloaded, "
                         f"a folder written by save_pretrained, or '{TINY}'): {e}") from None


def load_tokenizer(source: str | Path, max_length: int):
    if str(source) == TINY:
        return byte_tokenizer(max_length)
    check_no_custom_code(source, "tokenizer")
    try:
        return AutoTokenizer.from_pretrained(source, trust_remote_code=False)
    except (OSError, ValueError) as e:
        raise UsageError(f"cannot load the tokenizer of {source!r}: {e}") from None


def patch_means(values: torch.Tensor, mask: torch.Tensor, grid: int) -> tuple[torch.Tensor, torch.Tensor]:
    """Per patch of a grid x grid split: the mean of `values` (N, C, R, R) over the pixels where `mask`
    (N, R, R) holds, and the fraction of such pixels (N, 1, G, G)."""
    weight = mask[:, None].to(values.dtype)
    filled = F.adaptive_avg_pool2d(weight, grid)
    mean = F.adaptive_avg_pool2d(values * weight, grid) / filled.clamp(min=1e-6)
    return mean, filled


def normalised_xyz(xyz: torch.Tensor, geometry: ViewGeometry) -> torch.Tensor:
    """(..., 3, R, R) points of the view box -> [-1, 1]."""
    lower = torch.as_tensor(geometry.lower, dtype=xyz.dtype, device=xyz.device)[:, None, None]
    upper = torch.as_tensor(geometry.upper, dtype=xyz.dtype, device=xyz.device)[:, None, None]
    return (xyz - lower) / (upper - lower) * 2 - 1


class PositionEmbedding3D(nn.Module):
    """A patch's mean xyz (normalised to the view box) and how much of it is filled -> a token offset."""

    def __init__(self, channels: int):
        super().__init__()
        self.mlp = nn.Sequential(nn.Linear(4, channels), nn.GELU(), nn.Linear(channels, channels))

    def forward(self, xyz: torch.Tensor, mask: torch.Tensor, grid: int) -> torch.Tensor:
        """xyz (N, 3, R, R) in [-1, 1], mask (N, R, R) -> (N, G, G, channels)."""
        mean, filled = patch_means(xyz, mask, grid)
        return self.mlp(torch.cat([mean, filled], dim=1).permute(0, 2, 3, 1))


class PretrainedViewEncoder(nn.Module):
    """SigLIP vision (RGB) + DINOv2 (depth) + 3D position embedding -> (B, V, G, G, channels); without
    `dinov2` (the inputs ablation "rgb") no depth tokens, without `position` ("rgb", "rgbd") no 3D embedding."""

    def __init__(self, siglip_vision: nn.Module, dinov2: Dinov2Model | None, grid: int, channels: int,
                 geometry: ViewGeometry, position: bool = True):
        super().__init__()
        self.siglip, self.dinov2, self.grid, self.geometry = siglip_vision, dinov2, grid, geometry
        self.siglip_size = grid * siglip_vision.config.patch_size
        depth_dim = 0 if dinov2 is None else dinov2.config.hidden_size
        self.dinov2_size = None if dinov2 is None else grid * dinov2.config.patch_size
        self.project = nn.Linear(siglip_vision.config.hidden_size + depth_dim, channels)
        self.position = PositionEmbedding3D(channels) if position else None
        self.register_buffer("imagenet_mean", torch.tensor(IMAGENET_MEAN)[:, None, None], persistent=False)
        self.register_buffer("imagenet_std", torch.tensor(IMAGENET_STD)[:, None, None], persistent=False)

    def forward(self, rgb: torch.Tensor, depth: torch.Tensor, xyz: torch.Tensor, mask: torch.Tensor) -> torch.Tensor:
        bsz, nviews, _, r, _ = rgb.shape
        rgb, depth = rgb.flatten(0, 1), depth.flatten(0, 1)
        # SigLIP's processor maps [0, 1] to [-1, 1]
        pixels = F.interpolate(rgb, size=self.siglip_size, mode="bilinear", antialias=True, align_corners=False) * 2 - 1
        image_tokens = self.siglip(pixel_values=pixels, interpolate_pos_encoding=(
            self.siglip_size != self.siglip.config.image_size)).last_hidden_state  # SigLIP has no class token
        features = [image_tokens]
        if self.dinov2 is not None:
            extent = float((self.geometry.upper - self.geometry.lower).max())
            depth3 = (depth[:, None] / extent).expand(-1, 3, -1, -1)
            depth3 = F.interpolate(depth3, size=self.dinov2_size, mode="bilinear", antialias=True, align_corners=False)
            depth_tokens = self.dinov2(pixel_values=(depth3 - self.imagenet_mean) / self.imagenet_std).last_hidden_state
            features.append(depth_tokens[:, 1:])  # drop the class token
        tokens = self.project(torch.cat(features, dim=-1))
        tokens = tokens.view(-1, self.grid, self.grid, tokens.shape[-1])
        if self.position is not None:
            tokens = tokens + self.position(normalised_xyz(xyz.flatten(0, 1), self.geometry), mask.flatten(0, 1),
                                            self.grid)
        return tokens.view(bsz, nviews, self.grid, self.grid, -1)


class ScratchViewEncoder(nn.Module):
    """RVT-2's patchify: RGB (in [-1, 1]), depth, xyz (normalised to the box) and pixel coordinates (view,
    row, column in [-1, 1]): 10 channels -> one token per patch."""

    CHANNELS = 10

    def __init__(self, grid: int, channels: int, geometry: ViewGeometry):
        super().__init__()
        self.grid, self.geometry = grid, geometry
        patch = geometry.resolution // grid
        self.patchify = nn.Sequential(nn.Conv2d(self.CHANNELS, channels, patch, stride=patch),
                                      nn.GroupNorm(4, channels), nn.LeakyReLU(0.02))
        nviews, r = len(geometry.views), geometry.resolution
        view, row, column = torch.meshgrid(torch.linspace(-1, 1, nviews), torch.linspace(-1, 1, r),
                                           torch.linspace(-1, 1, r), indexing="ij")
        self.register_buffer("pixel_location", torch.stack([view, row, column], dim=1), persistent=False)

    def forward(self, rgb: torch.Tensor, depth: torch.Tensor, xyz: torch.Tensor, mask: torch.Tensor) -> torch.Tensor:
        bsz, nviews = rgb.shape[:2]
        extent = float((self.geometry.upper - self.geometry.lower).max())
        channels = torch.cat([rgb * 2 - 1, depth[:, :, None] / extent,
                              normalised_xyz(xyz, self.geometry) * mask[:, :, None],
                              self.pixel_location.expand(bsz, -1, -1, -1, -1)], dim=2)
        tokens = self.patchify(channels.flatten(0, 1))  # (B*V, C, G, G)
        return tokens.permute(0, 2, 3, 1).reshape(bsz, nviews, self.grid, self.grid, -1)


class TextEncoder(nn.Module):
    """Instructions -> (B, L, hidden) token features of a text transformer, padded to a fixed length as
    SigLIP and CLIP were trained (every position is a token the transformer attends to)."""

    def __init__(self, model: nn.Module, tokenizer, length: int):
        super().__init__()
        self.model, self.tokenizer, self.length = model, tokenizer, length

    @property
    def hidden_size(self) -> int:
        return self.model.config.hidden_size

    def forward(self, texts: list[str]) -> torch.Tensor:
        ids = self.tokenizer(list(texts), padding="max_length", truncation=True, max_length=self.length,
                             return_tensors="pt")["input_ids"]
        device = next(self.model.parameters()).device
        return self.model(input_ids=ids.to(device)).last_hidden_state
