"""H.264 videos written through imageio-ffmpeg's ffmpeg, with its failure detected where it happens.

imageio's writer never looks at ffmpeg's exit status, so a full disk or an encoder that died leaves a
truncated file that looks like a video. Here ffmpeg is run directly: `close` waits for it, and its exit
status and last message decide; a failure is an OSError, which the writers' `files.writing` turns into
`could not write PATH: ...`."""

from __future__ import annotations

import signal
import subprocess
import tempfile
from pathlib import Path

import numpy as np


class H264Writer:
    """RGB frames (H, W, 3) uint8, all of one size, into the container `path`'s suffix names (yuv420p).
    `options`: ffmpeg's output options (imageio's default quality by default); `block`: sides are scaled up to
    a multiple of it (16, as imageio does: what most players want), 1 to keep them."""

    def __init__(self, path: Path | str, fps: float, options: tuple[str, ...] = ("-crf", "25"), block: int = 16):
        self.path, self.fps, self.options, self.block = Path(path), fps, options, block
        self._process: subprocess.Popen | None = None
        self._log = None

    def _start(self, height: int, width: int) -> None:
        import imageio_ffmpeg

        scaled = [-(-n // self.block) * self.block for n in (width, height)]
        scale = ["-vf", f"scale={scaled[0]}:{scaled[1]}"] if scaled != [width, height] else []
        self._log = tempfile.TemporaryFile()  # not a pipe: ffmpeg never blocks on it while frames are written
        self._process = subprocess.Popen(
            [imageio_ffmpeg.get_ffmpeg_exe(), "-y", "-v", "error", "-f", "rawvideo", "-pix_fmt", "rgb24",
             "-s", f"{width}x{height}", "-r", str(self.fps), "-i", "-", "-an", "-vcodec", "libx264",
             "-pix_fmt", "yuv420p", *self.options, *scale, str(self.path)],
            stdin=subprocess.PIPE, stdout=subprocess.DEVNULL, stderr=self._log)

    def append_data(self, frame: np.ndarray) -> None:
        frame = np.ascontiguousarray(frame, dtype=np.uint8)
        if self._process is None:
            self._start(*frame.shape[:2])
        try:
            self._process.stdin.write(frame.tobytes())
        except BrokenPipeError:  # ffmpeg has stopped: close() says why
            self.close()
            raise OSError(f"ffmpeg stopped while frames were written to {self.path}") from None

    def close(self) -> None:
        """Wait for ffmpeg; OSError if it did not write the video whole."""
        if self._process is None:
            return
        process, self._process = self._process, None
        try:
            process.stdin.close()
        except BrokenPipeError:
            pass
        status = process.wait()
        self._log.seek(0)
        message = self._log.read().decode(errors="replace").strip().splitlines()
        self._log.close()
        if status < 0:
            raise OSError(f"ffmpeg was stopped by {signal.Signals(-status).name}")
        if status > 0:
            raise OSError(f"ffmpeg exited with status {status}" + (f": {message[-1]}" if message else ""))
