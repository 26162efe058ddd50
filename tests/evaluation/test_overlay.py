import numpy as np
import torch

from clap_core.evaluation.overlay import planner_panel, side_by_side


def test_panel_marks_the_keypoint_in_every_view_and_sits_beside_the_frame():
    views = torch.zeros(3, 3, 112, 112)
    keypoint = torch.tensor([[20.0, 30.0], [56.0, 56.0], [90.0, 10.0]])
    panel = planner_panel(views, keypoint, {"red block": keypoint + 10}, "press the maroon button", size=224)
    assert panel.shape == (224, 224, 3) and panel.dtype == np.uint8
    red = (panel[..., 0] > 200) & (panel[..., 1] < 80) & (panel[..., 2] < 80)
    for i, (u, v) in enumerate(keypoint.tolist()):  # 2 x 2 grid of 112 px cells, views at scale 1
        x0, y0 = (i % 2) * 112, (i // 2) * 112
        ring = red[y0 + int(v) - 7:y0 + int(v) + 8, x0 + int(u) - 7:x0 + int(u) + 8]
        assert ring.any(), f"no keypoint mark in view {i}"
    assert red.sum() < 0.02 * red.size  # marks, not a filled area
    text_cell = panel[112:, 112:]
    assert (text_cell[..., 0] > 200).any() and (text_cell[..., 2] < 80).any()  # yellow text was written
    frame = np.zeros((256, 256, 3), np.uint8)
    combined = side_by_side(frame, panel)
    assert combined.shape == (256, 512, 3)
    assert side_by_side(frame, None).shape == (256, 512, 3)
