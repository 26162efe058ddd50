"""The tiny planner's pointer head: every pixel pair of an answer read out of the image instead of written as
free digits (the tiny configuration only; a pretrained Qwen writes its coordinates itself).

A from-scratch Qwen2.5-VL learns the answer's text but not to ground its pixels (docs/design.md, Models: its
rotary positions shape attention, yet the values attention returns carry no position). The head adds the
dense readout that grounds it: for each point value of an answer (an object's or the keypoint's three
[u, v] pairs), the language model's last hidden state just before the value's first digit is the query -
it has read the views, the prompt and the answer so far (the object's name, the step instruction) - one
projection per view, scored against that view's patch features from the vision tower before the 2 x 2
merge (a 3 x 3 convolution gives each patch its neighbours, so a point beside an object can be pointed
at). Training: soft cross-entropy against a Gaussian over the patch centres (sigma `SIGMA_PATCHES`)
beside the text loss. Readout: the softmax-weighted mean of the patch centres in the 3 x 3 patches round
the best one, and the spread of the whole softmax along each image axis (its standard deviation), which
says how sure a view is: lifting weighs each view's estimate by it (`geometry.point_from_pixels`), so a
view that cannot see where a flat target lies does not pull the point off. The text side is unchanged
(the model still writes its digits); `rewrite_points` puts the readout into the answer text, which is then
parsed as any answer.

Patch order: each view must be one attention window of the vision tower (`window_size` at least the view
side: the tiny config's), so the tower's output is in the processor's order, 2 x 2 merge blocks in raster
order and raster order inside each block.
"""

from __future__ import annotations

import json
import re
from dataclasses import dataclass
from pathlib import Path
from typing import NamedTuple

import torch
from safetensors.torch import load_file, save_file

from ..errors import ClapError, UsageError
from .model import answer_loss, answer_only
from .prompts import N_VIEWS

HEAD_FILE = "pointer_head.safetensors"
HEAD_CONFIG = "pointer_head.json"
DIM = 64
MAX_DIM = 4096
SIGMA_PATCHES = 0.75
OFFSET_PATCHES = 1.5  # the farthest an offset reaches from its patch centre
# a point value of an answer: three [u, v] integer pairs
POINT_VALUE = re.compile(r"\[\[(\d+),(\d+)\],\[(\d+),(\d+)\],\[(\d+),(\d+)\]\]")


def point_values(answer: str) -> list[tuple[int, torch.Tensor]]:
    """(character index of the value's first digit, (3, 2) pixels) for every point value, in text order."""
    return [(m.start() + 2, torch.tensor([int(g) for g in m.groups()], dtype=torch.float64).reshape(N_VIEWS, 2))
            for m in POINT_VALUE.finditer(answer)]


def rewrite_points(answer: str, pixels: list[torch.Tensor]) -> str:
    """The answer with its point values, in text order, replaced by `pixels` ((3, 2) each, rounded)."""
    values = iter(pixels)

    def swap(_):
        p = torch.floor(next(values).double() + 0.5).long().tolist()
        return json.dumps(p, separators=(",", ":"))

    return POINT_VALUE.sub(swap, answer)


def query_token_indices(tokenizer, answer: str) -> tuple[list[int], list[torch.Tensor]]:
    """For each point value of `answer`: the index (among the answer's tokens) of the token that ends where
    the value's first digit starts - the last token the language model has read before writing it - and
    the value's pixels."""
    values = point_values(answer)
    if not values:
        return [], []
    offsets = tokenizer(answer, add_special_tokens=False, return_offsets_mapping=True)["offset_mapping"]
    ends = {end: i for i, (_, end) in enumerate(offsets)}
    indices = []
    for first_digit, _ in values:
        if first_digit not in ends:  # digits are single tokens, so a token always ends there
            raise ClapError(f"no token ends before the pixel at character {first_digit} of {answer!r}")
        indices.append(ends[first_digit])
    return indices, [pixels for _, pixels in values]


def patch_grids(vision_hidden: torch.Tensor, grid_thw: torch.Tensor, merge: int) -> torch.Tensor:
    """The vision tower's pre-merge output (patches of all images, processor order) -> (images, dim, h, w)."""
    t, h, w = (int(x) for x in grid_thw[0])
    if t != 1 or bool((grid_thw != grid_thw[0]).any()):
        raise ClapError(f"the pointer reads still images of one size, got grids {grid_thw.tolist()}")
    n, dim = grid_thw.shape[0], vision_hidden.shape[-1]
    x = vision_hidden.reshape(n, h // merge, w // merge, merge, merge, dim)
    return x.permute(0, 5, 1, 3, 2, 4).reshape(n, dim, h, w)


class PointScores(NamedTuple):
    """A pointer's output for Q queries over one view grid of h x w patches: logits (Q, 3, h * w) and, with the
    offset refinement, offsets (Q, 3, h * w, 2): pixels from each patch's centre to where the point lies."""
    logits: torch.Tensor
    offsets: torch.Tensor | None = None

    def float(self) -> "PointScores":
        return PointScores(self.logits.float(), None if self.offsets is None else self.offsets.float())


class PointReadout(NamedTuple):
    """Read-out points of Q queries: pixels (Q, 3, 2) and their spread (Q, 3, 2), the standard deviation in
    pixels of each view's softmax along u and v."""
    pixels: torch.Tensor
    spread: torch.Tensor


class PointerHead(torch.nn.Module):
    """offsets: also regress, per patch, where the point lies relative to the patch centre (up to
    OFFSET_PATCHES patches away), so that the readout is not bound to the patch grid."""

    def __init__(self, text_dim: int, vision_dim: int, patch_size: int, dim: int = DIM, offsets: bool = False):
        super().__init__()
        self.patch_size, self.dim = patch_size, dim
        self.key_norm = torch.nn.LayerNorm(vision_dim)
        self.key = torch.nn.Conv2d(vision_dim, dim, kernel_size=3, padding=1)
        self.query = torch.nn.Linear(text_dim, N_VIEWS * dim)
        self.offset = torch.nn.Linear(dim, 2) if offsets else None

    def score(self, queries: torch.Tensor, grids: torch.Tensor, first_image: torch.Tensor) -> PointScores:
        """queries (Q, text_dim); grids (images, vision_dim, h, w); first_image (Q,): the index of each query's
        top view (its side and front views follow) -> scores over each view's patches."""
        keys = self.key(self.key_norm(grids.permute(0, 2, 3, 1)).permute(0, 3, 1, 2)).flatten(2)  # (images, dim, hw)
        views = first_image[:, None] + torch.arange(N_VIEWS, device=first_image.device)
        q = self.query(queries).reshape(len(queries), N_VIEWS, 1, self.dim)
        view_keys = keys[views]  # (Q, 3, dim, hw)
        logits = (q @ view_keys).squeeze(2) / self.dim ** 0.5
        if self.offset is None:
            return PointScores(logits)
        # the query's match with each patch's key says which part of the object the patch shows
        offsets = torch.tanh(self.offset(q * view_keys.transpose(2, 3))) * (OFFSET_PATCHES * self.patch_size)
        return PointScores(logits, offsets)

    def centres(self, h: int, w: int, like: torch.Tensor) -> torch.Tensor:
        """(h * w, 2) pixel (u, v) of every patch centre (pixel centres at integers)."""
        rows, cols = torch.meshgrid(torch.arange(h, device=like.device), torch.arange(w, device=like.device),
                                    indexing="ij")
        uv = torch.stack([cols, rows], -1).reshape(-1, 2).to(like.dtype)
        return uv * self.patch_size + (self.patch_size - 1) / 2

    def loss(self, scores: PointScores, targets: torch.Tensor, h: int, w: int) -> torch.Tensor:
        """Soft cross-entropy against a Gaussian (sigma SIGMA_PATCHES patches) round each target pixel (Q, 3, 2);
        with offsets, plus the L1 distance (in patches) between each patch's point and the target, over the
        patches within OFFSET_PATCHES of it (those a readout may start from)."""
        logits = scores.logits
        centres = self.centres(h, w, logits)
        offset = targets[:, :, None].to(logits.dtype) - centres[None, None]  # (Q, 3, hw, 2)
        target = torch.softmax(-(offset ** 2).sum(-1) / (2 * (SIGMA_PATCHES * self.patch_size) ** 2), dim=-1)
        loss = -(target * torch.log_softmax(logits, dim=-1)).sum(-1).mean()
        if scores.offsets is None:
            return loss
        near = (offset.abs() <= OFFSET_PATCHES * self.patch_size).all(-1)
        miss = (scores.offsets - offset).abs().sum(-1) / self.patch_size
        return loss + (miss * near).sum() / near.sum().clamp(min=1)

    def readout(self, scores: PointScores, h: int, w: int) -> PointReadout:
        """The points: the softmax-weighted mean, over the 3 x 3 patches round the best one, of their centres
        (moved by their offsets, if any), kept inside the view (an offset may reach past its edge); their
        spread: the standard deviation of the whole softmax over the patches' points along u and v, floored
        at the sigma the training targets have (a perfectly sure view's softmax is the target Gaussian)."""
        logits = scores.logits
        centres = self.centres(h, w, logits)
        points = centres if scores.offsets is None else centres + scores.offsets  # (hw, 2) or (Q, 3, hw, 2)
        best = centres[logits.argmax(-1)]  # (Q, 3, 2)
        near = ((centres[None, None] - best[:, :, None]).abs() <= self.patch_size * 1.01).all(-1)
        weights = torch.softmax(logits.masked_fill(~near, float("-inf")), dim=-1)
        last = torch.tensor([w, h], dtype=logits.dtype, device=logits.device) * self.patch_size - 1
        pixels = torch.minimum((weights[..., None] * points).sum(-2).clamp(min=0), last)
        probs = torch.softmax(logits, dim=-1)[..., None]
        mean = (probs * points).sum(-2, keepdim=True)
        spread = ((probs * (points - mean) ** 2).sum(-2)).sqrt().clamp(min=SIGMA_PATCHES * self.patch_size)
        return PointReadout(pixels, spread)


class GroundedPlanner(torch.nn.Module):
    """Qwen2.5-VL (`vlm`) with a pointer head. `forward` takes the model inputs plus, for the pointer loss,
    pointer_rows / pointer_tokens (Q,): each query's batch row and sequence position, pointer_images (Q,): its
    top view's image index, pointer_targets (Q, 3, 2); it returns the text loss plus `pointer_weight` times
    the pointer loss, with both parts."""

    def __init__(self, vlm, head: PointerHead | None = None, pointer_weight: float = 1.0, offsets: bool = False):
        super().__init__()
        visual = vlm.model.visual
        self.vlm = vlm
        self.head = head or PointerHead(vlm.config.text_config.hidden_size, visual.config.hidden_size,
                                        visual.config.patch_size, offsets=offsets)
        self.pointer_weight = pointer_weight
        self._vision: list[torch.Tensor] = []
        visual.register_forward_hook(lambda module, args, output: self._vision.append(output.last_hidden_state))

    @property
    def config(self):
        return self.vlm.config

    @property
    def generation_config(self):
        return self.vlm.generation_config

    def generate(self, **kwargs):
        self._vision.clear()
        try:
            return self.vlm.generate(**kwargs)
        finally:
            self._vision.clear()

    def _check_window(self, grid_thw: torch.Tensor) -> None:
        visual = self.vlm.model.visual
        side = int(grid_thw[0, 1:].max()) * visual.config.patch_size
        if visual.config.window_size < side:
            raise ClapError(f"the pointer needs each view in one attention window: window_size "
                            f"{visual.config.window_size} < view side {side} px")

    def _run(self, inputs: dict, **kwargs) -> tuple[object, torch.Tensor]:
        """The language model's output (with hidden states) and the views' patch grids (images, dim, h, w)."""
        self._vision.clear()
        try:
            out = self.vlm(**inputs, output_hidden_states=True, **kwargs)
            vision = self._vision[0]
        finally:
            self._vision.clear()
        grid = inputs["image_grid_thw"]
        self._check_window(grid)
        return out, patch_grids(vision, grid, self.vlm.model.visual.spatial_merge_size)

    def point_scores(self, rows, tokens, images, **inputs) -> tuple[PointScores, object, tuple[int, int]]:
        out, grids = self._run(inputs)
        queries = out.hidden_states[-1][rows, tokens]
        return self.head.score(queries, grids.to(queries.dtype), images), out, tuple(grids.shape[-2:])

    def prefill(self, inputs: dict, **kwargs) -> tuple[object, torch.Tensor]:
        """A prompt's forward for incremental decoding (kwargs: the cache): its output and its views' grids."""
        return self._run(inputs, use_cache=True, **kwargs)

    @torch.no_grad()
    def read_point(self, query: torch.Tensor, grids: torch.Tensor) -> PointReadout:
        """(3, 2) pixels and their spread for one query (text_dim,) over one conversation's three views' grids."""
        scores = self.head.score(query[None], grids.to(query.dtype), torch.zeros(1, dtype=torch.long, device=query.device))
        pixels, spread = self.head.readout(scores.float(), *grids.shape[-2:])
        return PointReadout(pixels[0], spread[0])

    def forward(self, pointer_rows=None, pointer_tokens=None, pointer_images=None, pointer_targets=None, **inputs):
        """With `labels` among the inputs: the text loss on logits at the answer positions only."""
        inputs, targets = answer_only(inputs)
        if pointer_rows is None or len(pointer_rows) == 0 or "pixel_values" not in inputs:
            text = answer_loss(self.vlm(**inputs).logits, targets)
            return {"loss": text, "text_loss": text.detach(), "pointer_loss": text.new_zeros(())}
        scores, out, (h, w) = self.point_scores(pointer_rows, pointer_tokens, pointer_images, **inputs)
        pointer = self.head.loss(scores, pointer_targets, h, w)
        text = answer_loss(out.logits, targets)
        return {"loss": text + self.pointer_weight * pointer, "text_loss": text.detach(),
                "pointer_loss": pointer.detach()}

    @torch.no_grad()
    def point(self, rows, tokens, images, **inputs) -> PointReadout:
        """The points (Q, 3, 2) read out for the queries, with their spread."""
        scores, _, (h, w) = self.point_scores(rows, tokens, images, **inputs)
        return self.head.readout(scores.float(), h, w)

    def save_pretrained(self, directory: Path | str) -> None:
        directory = Path(directory)
        self.vlm.save_pretrained(directory)
        save_file({k: v.detach().cpu().contiguous() for k, v in self.head.state_dict().items()}, directory / HEAD_FILE)
        (directory / HEAD_CONFIG).write_text(json.dumps({"dim": self.head.dim, "pointer_weight": self.pointer_weight,
                                                         "offsets": self.head.offset is not None}))

    @classmethod
    def from_pretrained(cls, directory: Path | str, vlm) -> "GroundedPlanner":
        """The head saved in `directory` on `vlm` (loaded from the same folder), its settings typed and bounded
        as a config file's, its weights loaded strictly."""
        from ..training import from_plain

        directory = Path(directory)
        try:
            settings = from_plain(HeadSettings, json.loads((directory / HEAD_CONFIG).read_text()),
                                  str(directory / HEAD_CONFIG))
            visual = vlm.model.visual
            head = PointerHead(vlm.config.text_config.hidden_size, visual.config.hidden_size,
                               visual.config.patch_size, settings.dim, settings.offsets)
            head.load_state_dict(load_file(directory / HEAD_FILE))
        except UsageError:
            raise
        except (OSError, ValueError, KeyError, RuntimeError) as e:
            raise ClapError(f"cannot load the planner's pointer head from {directory}: {str(e).splitlines()[0]}") from None
        return cls(vlm, head, settings.pointer_weight)


@dataclass(frozen=True)
class HeadSettings:
    """pointer_head.json: the head's width (DIM; bounded, so that a forged one allocates nothing absurd), its loss
    weight and whether it regresses offsets."""

    dim: int = DIM
    pointer_weight: float = 1.0
    offsets: bool = False

    def __post_init__(self):
        if not 1 <= self.dim <= MAX_DIM:
            raise ValueError(f"dim must lie in 1..{MAX_DIM}, got {self.dim}")
        if not self.pointer_weight >= 0:
            raise ValueError(f"pointer_weight must not be negative, got {self.pointer_weight}")


def has_pointer(directory: Path | str) -> bool:
    return (Path(directory) / HEAD_FILE).is_file()
