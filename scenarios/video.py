"""MP4 videos that play anywhere: H.264 (yuv420p, faststart) through imageio-ffmpeg.

OpenCV's own writer can only write MPEG-4 part 2 (`mp4v`) without an encoder of
the system's, and browsers, GitHub and Foxglove do not play that. imageio-ffmpeg
ships an ffmpeg binary with libx264 in its wheel, so every machine that installs
the project can write H.264. Frames are BGR (OpenCV's order) of one size; odd
sizes are padded to even (yuv420p needs it).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from bridge.errors import GesturearmError


class H264Writer:
    """Write BGR frames to an H.264 MP4; `write(img)` each, then `close()` (or `with`)."""

    def __init__(self, path: Path | str, fps: float, crf: int = 23):
        self.path = Path(path)
        self.fps = float(fps)
        self.crf = int(crf)
        self.frames = 0
        self._gen = None
        self._size: tuple[int, int] | None = None

    def _open(self, w: int, h: int) -> None:
        import imageio_ffmpeg

        self.path.parent.mkdir(parents=True, exist_ok=True)
        self._size = (w + w % 2, h + h % 2)
        self._gen = imageio_ffmpeg.write_frames(
            str(self.path), self._size, fps=self.fps, codec="libx264", pix_fmt_in="bgr24",
            pix_fmt_out="yuv420p", quality=None, macro_block_size=1, ffmpeg_log_level="error",
            output_params=["-crf", str(self.crf), "-preset", "veryfast", "-movflags", "+faststart"])
        self._gen.send(None)

    def write(self, img: np.ndarray) -> None:
        """Append one frame (h, w, 3) uint8 BGR; every frame has the first one's size."""
        if img.ndim != 3 or img.shape[2] != 3 or img.dtype != np.uint8:
            raise GesturearmError(f"video frames must be (h, w, 3) uint8 BGR, got {img.dtype} {img.shape}")
        h, w = img.shape[:2]
        if self._gen is None:
            self._open(w, h)
        W, H = self._size
        if (w + w % 2, h + h % 2) != (W, H):
            raise GesturearmError(f"{self.path}: frame {w}x{h} differs from the first frame's size")
        if (w, h) != (W, H):
            img = np.pad(img, ((0, H - h), (0, W - w), (0, 0)))
        self._gen.send(np.ascontiguousarray(img).tobytes())
        self.frames += 1

    def close(self) -> None:
        """Finish the file (idempotent)."""
        if self._gen is not None:
            gen, self._gen = self._gen, None
            gen.close()

    def release(self) -> None:
        """`close`, under OpenCV's name."""
        self.close()

    def __enter__(self) -> H264Writer:
        return self

    def __exit__(self, *exc) -> None:
        self.close()
