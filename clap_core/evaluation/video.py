"""MP4 videos of episodes from a camera sampled during motion (every few physics steps). The default
camera is `overview`, which sees the arm and the robot-facing side of the objects (drawer fronts,
handles); any camera of `clap_core.sim.cameras.STATIC_CAMERAS` can be chosen."""

from __future__ import annotations

import os
from pathlib import Path
from typing import Callable

import numpy as np

from ..files import writing
from ..h264 import H264Writer
from ..sim.cameras import VIDEO_CAMERA, CameraConfig, Cameras
from ..tasks.env import TaskEnv
from .overlay import side_by_side


class VideoRecorder:
    """Hooks into the physics loop of `env` and grabs a frame every 1/fps seconds of simulated time.
    panel: returns an image shown to the right of every frame (what the policy thinks, e.g. the planner's
    views with its keypoint), or None while there is nothing to show; frames keep one width either way."""

    def __init__(self, env: TaskEnv, camera: str = VIDEO_CAMERA, fps: int = 20, size: int = 256,
                 panel: Callable[[int], np.ndarray | None] | None = None):
        self.env, self.camera, self.fps = env, camera, fps
        self.size, self.panel = size, panel
        self.frames: list[np.ndarray] = []
        self._every = max(1, round(env.world.physics.rate_hz / fps))
        self._count = 0

    def attach(self) -> None:
        """Start recording; call after env.reset (a reset clears the physics callbacks)."""
        self._cameras = Cameras(self.env.world, self.env.robot.id, CameraConfig(self.size, (self.camera,)))
        self.frames.append(self._grab())
        self.env.on_sim_step(self._on_step)

    def _grab(self) -> np.ndarray:
        frame = self._cameras.render(self.camera).rgb
        return frame if self.panel is None else side_by_side(frame, self.panel(self.size))

    def _on_step(self) -> None:
        self._count += 1
        if self._count % self._every == 0:
            self.frames.append(self._grab())

    def write(self, path: Path) -> None:
        """Write the video atomically (H.264, in the container the suffix names): nothing stands under `path`
        unless ffmpeg wrote it whole. A disk or an encoder that fails is a ClapError (exit code 1)."""
        path = Path(path)
        self.frames.append(self._grab())
        tmp = path.with_name(f".{path.stem}.{os.getpid()}.tmp{path.suffix}")
        try:
            with writing(path):
                path.parent.mkdir(parents=True, exist_ok=True)
                writer = H264Writer(tmp, self.fps)
                try:
                    for frame in self.frames:
                        writer.append_data(frame)
                finally:
                    writer.close()
                os.replace(tmp, path)
        finally:
            tmp.unlink(missing_ok=True)
