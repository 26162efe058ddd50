"""RVT-2's heads on the multi-view transformer's output, and their losses.

- Translation: one heatmap per view at the views' resolution, through a learned convex up-sampler (each
  output pixel a softmax-weighted mix of the 3x3 coarse cells around it); `lift_heatmaps` makes it a 3D point.
- Rotation, gripper, ignore-collisions: read from every view's global max-pool and its feature at the point
  (the true one in training, the predicted one at inference). Rotation is 72 classes per Euler axis, x, then
  y conditioned on x, then z on both (teacher forcing in training, with RVT-2's jitter of the given classes).
- Losses: cross-entropy against a Gaussian heatmap target (sigma 1.5 px, cut at 3 sigma, normalised) and
  against the classes.
"""

from __future__ import annotations

from dataclasses import dataclass

import torch
import torch.nn.functional as F
from torch import nn


class ConvexUpSampler(nn.Module):
    """(N, C, G, G) -> (N, out, G*ratio, G*ratio)."""

    def __init__(self, channels: int, ratio: int, out: int = 1, kernel: int = 3, mask_scale: float = 0.1):
        super().__init__()
        self.ratio, self.kernel, self.mask_scale, self.out = ratio, kernel, mask_scale, out
        self.low = nn.Sequential(nn.Conv2d(channels, 2 * channels, 3, padding=1), nn.ReLU(),
                                 nn.Conv2d(2 * channels, 2 * channels, 3, padding=1), nn.ReLU(),
                                 nn.Conv2d(2 * channels, out, 3, padding=1))
        self.mask = nn.Sequential(nn.Conv2d(channels, 2 * channels, 3, padding=1), nn.ReLU(),
                                  nn.Conv2d(2 * channels, ratio * ratio * kernel * kernel, 1))

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        n, _, g, _ = x.shape
        r, k = self.ratio, self.kernel
        weights = torch.softmax((self.mask_scale * self.mask(x)).view(n, 1, k * k, r, r, g, g), dim=2)
        neighbours = F.unfold(self.low(x), kernel_size=k, padding=k // 2).view(n, self.out, k * k, 1, 1, g, g)
        up = (neighbours * weights).sum(dim=2)  # (n, out, r, r, g, g)
        return up.permute(0, 1, 4, 2, 5, 3).reshape(n, self.out, g * r, g * r)


def features_at(features: torch.Tensor, pixels: torch.Tensor, resolution: int) -> torch.Tensor:
    """Bilinear read of grid features (B, V, C, G, G) at image pixels (B, V, 2) (u, v; centres at integers
    of the R x R image) -> (B, V, C)."""
    bsz, nviews, c, g, _ = features.shape
    normalised = (pixels + 0.5) / resolution * 2 - 1  # grid_sample's align_corners=False coordinates
    out = F.grid_sample(features.flatten(0, 1), normalised.reshape(bsz * nviews, 1, 1, 2).to(features.dtype),
                        mode="bilinear", align_corners=False)
    return out.view(bsz, nviews, c)


def mlp(inputs: int, hidden: int, outputs: int) -> nn.Sequential:
    return nn.Sequential(nn.Linear(inputs, hidden), nn.ReLU(), nn.Linear(hidden, hidden // 2), nn.ReLU(),
                         nn.Linear(hidden // 2, outputs))


@dataclass
class HeadOutput:
    heatmaps: torch.Tensor  # (B, V, R, R) logits
    rotation: torch.Tensor | None = None  # (B, 3, bins) logits; y given x, z given x and y
    gripper: torch.Tensor | None = None  # (B, 2) logits: closed, open
    collision: torch.Tensor | None = None  # (B, 2) logits: avoid, ignore collisions


class TranslationHead(nn.Module):
    def __init__(self, channels: int, ratio: int):
        super().__init__()
        self.up = ConvexUpSampler(channels, ratio)

    def forward(self, features: torch.Tensor) -> torch.Tensor:
        """(B, V, C, G, G) -> (B, V, R, R)."""
        bsz, nviews = features.shape[:2]
        up = self.up(features.flatten(0, 1))
        return up.view(bsz, nviews, *up.shape[-2:])


class RotationGripperHead(nn.Module):
    def __init__(self, channels: int, views: int, bins: int):
        super().__init__()
        inputs = 2 * views * channels
        self.bins = bins
        self.norm = nn.LayerNorm(inputs)
        self.axes = nn.ModuleList(mlp(inputs, inputs, bins) for _ in range(3))
        self.given = nn.ModuleList(nn.Embedding(bins, inputs) for _ in range(2))  # x's class, then y's
        self.flags = mlp(inputs, inputs, 4)

    def forward(self, features: torch.Tensor, pixels: torch.Tensor, resolution: int,
                given: torch.Tensor | None = None) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
        """features (B, V, C, G, G), pixels (B, V, 2) where to read them; given (B, 2): the classes of x and y
        to condition on (training), None: each axis conditions on the previous axes' argmax."""
        pooled = features.amax(dim=(-2, -1)).flatten(1)
        at_point = features_at(features, pixels, resolution).flatten(1)
        feat = torch.cat([pooled, at_point], dim=-1)
        flags = self.flags(feat)
        feat = self.norm(feat)
        logits, condition = [], feat
        for axis in range(3):
            logits.append(self.axes[axis](condition))
            if axis < 2:
                chosen = given[:, axis] if given is not None else logits[-1].argmax(dim=-1)
                condition = condition + self.given[axis](chosen)
        return torch.stack(logits, dim=1), flags[:, :2], flags[:, 2:]


def heatmap_targets(pixels: torch.Tensor, resolution: int, sigma: float = 1.5) -> torch.Tensor:
    """(B, V, 2) target pixels -> (B, V, R, R) Gaussians of `sigma` px cut at 3 sigma, each summing to 1
    (all zero where the target lies off the image)."""
    coords = torch.arange(resolution, device=pixels.device, dtype=pixels.dtype)
    du = coords - pixels[..., 0, None]  # (B, V, R) along columns
    dv = coords - pixels[..., 1, None]
    squared = du[..., None, :] ** 2 + dv[..., :, None] ** 2  # (B, V, rows, columns)
    gauss = torch.exp(-squared / (2 * sigma ** 2)) * (squared <= (3 * sigma) ** 2)
    total = gauss.sum(dim=(-2, -1), keepdim=True)
    return torch.where(total > 0, gauss / total.clamp(min=1e-12), gauss)


def heatmap_loss(logits: torch.Tensor, targets: torch.Tensor) -> torch.Tensor:
    """Cross-entropy of each view's softmax against its target distribution, averaged over the views that
    have a target."""
    log_probs = torch.log_softmax(logits.flatten(-2).float(), dim=-1)
    target = targets.flatten(-2)
    has_target = target.sum(-1) > 0
    per_view = -(target * log_probs).sum(-1)
    return (per_view * has_target).sum() / has_target.sum().clamp(min=1)
