"""Streaming an .npz stack frame by frame gives numpy's own arrays, and bad files are named."""

from __future__ import annotations

import numpy as np
import pytest

from perception.errors import PerceptionError
from perception.sources import RecordedSource
from perception.sources.npz_frames import NpzFrames


@pytest.mark.parametrize("save", [np.savez, np.savez_compressed])
def test_frames_are_numpys_and_the_recording_reads_them_in_order(tmp_path, save):
    rng = np.random.default_rng(0)
    depth = rng.integers(1, 4000, (12, 30, 40)).astype(np.uint16)
    amp = rng.random((12, 30, 40)).astype(np.float32)
    save(tmp_path / "r.npz", depth=depth, amplitude=amp, fx=30.0, fy=30.0, cx=20.0, cy=15.0,
         stamps_ns=np.arange(12) * 7)
    frames = list(NpzFrames(tmp_path / "r.npz", "depth"))
    np.testing.assert_array_equal(np.stack(frames), np.load(tmp_path / "r.npz")["depth"])
    rec = list(RecordedSource(tmp_path / "r.npz"))
    assert [f.stamp_ns for f in rec] == list(range(0, 84, 7))
    np.testing.assert_allclose(rec[5].depth, depth[5] * 0.001, rtol=1e-6)
    np.testing.assert_array_equal(rec[11].amplitude, amp[11])


def test_object_arrays_missing_arrays_and_odd_amplitudes_are_refused(tmp_path):
    np.savez(tmp_path / "o.npz", depth=np.array([{}, 1], dtype=object))
    with pytest.raises(PerceptionError, match="Python objects"):
        NpzFrames(tmp_path / "o.npz", "depth")
    np.savez(tmp_path / "n.npz", other=np.zeros(3))
    with pytest.raises(PerceptionError, match="'depth' array"):
        RecordedSource(tmp_path / "n.npz")
    np.savez(tmp_path / "a.npz", depth=np.ones((3, 4, 5)), amplitude=np.ones((3, 4, 4)), fx=1.0, fy=1.0,
             cx=2.0, cy=2.0)
    with pytest.raises(PerceptionError, match="'amplitude'"):
        RecordedSource(tmp_path / "a.npz")
