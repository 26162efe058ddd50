"""What the planner thought, drawn beside a video frame: its three projected views with the predicted
keypoint (red) and task-related objects (cyan), and the step instruction as text.

    panel = planner_panel(views_rgb, keypoint_pixels, objects, step, size=256)   # (256, 256, 3) uint8
    frame = side_by_side(camera_frame, panel)
"""

from __future__ import annotations

import textwrap

import numpy as np
import torch
from PIL import Image, ImageDraw, ImageFont


def _as_image(rgb: torch.Tensor | np.ndarray) -> Image.Image:
    """A (3, R, R) view in [0, 1] -> a PIL image."""
    array = rgb.detach().cpu().float().numpy() if isinstance(rgb, torch.Tensor) else np.asarray(rgb, dtype=np.float32)
    return Image.fromarray((np.clip(array.transpose(1, 2, 0), 0, 1) * 255).astype(np.uint8))


def _mark(draw: ImageDraw.ImageDraw, u: float, v: float, radius: float, colour: str, width: int = 2) -> None:
    draw.ellipse((u - radius, v - radius, u + radius, v + radius), outline=colour, width=width)


def planner_panel(views_rgb, keypoint_pixels, objects: dict | None, step: str, size: int = 256,
                  view_names=("top", "front", "side")) -> np.ndarray:
    """A size x size panel: the three views in a 2 x 2 grid with the step instruction in the fourth cell.
    views_rgb (3, 3, R, R) in [0, 1]; keypoint_pixels (3, 2) (u, v) per view or None; objects name -> (3, 2)."""
    cell = size // 2
    panel = Image.new("RGB", (size, size), (20, 20, 20))
    font = ImageFont.load_default()
    resolution = views_rgb.shape[-1]
    scale = cell / resolution
    for i, name in enumerate(view_names):
        image = _as_image(views_rgb[i]).resize((cell, cell), Image.NEAREST)
        draw = ImageDraw.Draw(image)
        for label, pixels in (objects or {}).items():
            u, v = (float(x) * scale for x in pixels[i])
            _mark(draw, u, v, 3, "cyan", 1)
            draw.text((u + 4, v - 4), str(label), fill="cyan", font=font)
        if keypoint_pixels is not None:
            u, v = (float(x) * scale for x in keypoint_pixels[i])
            _mark(draw, u, v, 5, "red")
        draw.text((3, 2), name, fill="white", font=font)
        panel.paste(image, ((i % 2) * cell, (i // 2) * cell))
    text = ImageDraw.Draw(panel)
    chars = max(8, cell // 6)  # the default bitmap font is about 6 px a character
    lines = textwrap.wrap(step or "(no step)", chars)[: max(1, cell // 12)]
    for n, line in enumerate(lines):
        text.text((cell + 4, cell + 4 + 12 * n), line, fill="yellow", font=font)
    return np.asarray(panel)


def side_by_side(frame: np.ndarray, panel: np.ndarray | None) -> np.ndarray:
    """The camera frame with the panel to its right (a blank panel when the planner has not spoken yet)."""
    if panel is None:
        panel = np.full_like(frame, 20)
    if panel.shape[0] != frame.shape[0]:
        panel = np.asarray(Image.fromarray(panel).resize((frame.shape[0], frame.shape[0]), Image.NEAREST))
    return np.concatenate([frame, panel], axis=1)
