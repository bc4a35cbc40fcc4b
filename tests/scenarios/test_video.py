"""H.264 videos: what ffmpeg's own reader sees in the file (codec, size, frames, colours)."""

from __future__ import annotations

import imageio_ffmpeg
import numpy as np
import pytest

from bridge.errors import GesturearmError
from scenarios.video import H264Writer


def test_odd_sized_frames_become_an_h264_file_ffmpeg_reads_back(tmp_path):
    path = tmp_path / "v.mp4"
    with H264Writer(path, fps=30) as w:
        for i in range(15):
            img = np.zeros((51, 77, 3), np.uint8)
            img[:, :, 2] = 200  # red in BGR
            img[:, : 5 * i + 1, 1] = 150
            w.write(img)
    reader = imageio_ffmpeg.read_frames(str(path))
    meta = next(reader)
    assert meta["codec"] == "h264" and meta["pix_fmt"].startswith("yuv420p")
    assert meta["size"] == (78, 52)  # padded to even for yuv420p
    frames = [np.frombuffer(f, np.uint8).reshape(52, 78, 3) for f in reader]  # RGB
    assert len(frames) == 15
    centre = frames[0][20:30, 40:60].reshape(-1, 3).mean(0)
    assert centre[0] > 150 and centre[1] < 60  # red survives the encoding


def test_frames_of_another_size_or_type_are_refused(tmp_path):
    w = H264Writer(tmp_path / "v.mp4", fps=10)
    w.write(np.zeros((40, 60, 3), np.uint8))
    with pytest.raises(GesturearmError, match="differs"):
        w.write(np.zeros((42, 60, 3), np.uint8))
    with pytest.raises(GesturearmError, match="uint8 BGR"):
        w.write(np.zeros((40, 60), np.float32))
    w.close()
    w.close()
