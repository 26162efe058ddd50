"""RVT-2's multi-view transformer: per-view image tokens with the proprioception tiled onto them, a learned
position encoding, attention layers within each view, then joint layers over every view's tokens and the
language tokens; the image tokens come out on their grid for the heads."""

from __future__ import annotations

import torch
from timm.layers import GluMlp
from timm.models.vision_transformer import Block
from torch import nn


class MultiViewTransformer(nn.Module):
    def __init__(self, channels: int, proprio_dim: int, text_dim: int, views: int, grid: int, width: int,
                 heads: int, within_layers: int, joint_layers: int, mlp_ratio: float = 4.0):
        """channels: the encoders' token width (RVT-2: 64); the proprioception gets as many, so tokens are
        2 x channels wide outside the attention and `width` inside it."""
        super().__init__()
        self.views, self.grid = views, grid
        token = 2 * channels
        self.out_channels = token
        self.proprio = nn.Sequential(nn.Linear(proprio_dim, channels), nn.LayerNorm(channels), nn.LeakyReLU(0.02))
        self.language = nn.Sequential(nn.Linear(text_dim, token), nn.LayerNorm(token), nn.LeakyReLU(0.02))
        self.position = nn.Parameter(torch.randn(1, views * grid * grid, token) * 0.02)
        self.into_attention = nn.Linear(token, width)
        self.out_of_attention = nn.Linear(width, token)

        def block():  # pre-norm attention + GEGLU feed-forward (GluMlp halves its hidden width for the gate)
            return Block(width, heads, mlp_ratio=2 * mlp_ratio, qkv_bias=True, act_layer=nn.GELU, mlp_layer=GluMlp)

        self.within = nn.ModuleList(block() for _ in range(within_layers))
        self.joint = nn.ModuleList(block() for _ in range(joint_layers))

    def forward(self, tokens: torch.Tensor, proprio: torch.Tensor, text: torch.Tensor) -> torch.Tensor:
        """tokens (B, V, G, G, channels), proprio (B, P), text (B, L, text_dim) -> (B, V, 2 channels, G, G)."""
        bsz, nviews, g = tokens.shape[0], tokens.shape[1], tokens.shape[2]
        p = self.proprio(proprio)[:, None, None, None].expand(-1, nviews, g, g, -1)
        x = torch.cat([tokens, p], dim=-1).reshape(bsz, nviews * g * g, -1) + self.position
        x = self.into_attention(x)
        x = x.view(bsz * nviews, g * g, -1)
        for layer in self.within:
            x = layer(x)
        lang = self.into_attention(self.language(text))
        x = torch.cat([lang, x.view(bsz, nviews * g * g, -1)], dim=1)
        for layer in self.joint:
            x = layer(x)
        x = self.out_of_attention(x[:, lang.shape[1]:])
        return x.view(bsz, nviews, g, g, -1).permute(0, 1, 4, 2, 3)
