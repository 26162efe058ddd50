"""Frames of a rollout video at the given shares of its length, side by side, to look at without a player:

    python examples/video_frames.py VIDEO OUT.png [5 35 65 98]
"""
import sys

import imageio.v3 as iio
import matplotlib.pyplot as plt

video, out, *shares = sys.argv[1:]
frames = iio.imread(video)
picks = [round(float(s) / 100 * (len(frames) - 1)) for s in (shares or [5, 35, 65, 98])]
fig, axes = plt.subplots(1, len(picks), figsize=(4 * len(picks), 4 * frames.shape[1] / frames.shape[2]))
for ax, i in zip(axes, picks):
    ax.imshow(frames[i]); ax.set_title(f"frame {i} of {len(frames)}"); ax.axis("off")
fig.tight_layout(); fig.savefig(out, dpi=100)
