"""Writing depth frames as a RealSense recording, through the SDK itself.

The frames go through a librealsense `software_device` (a camera made of
software: a depth sensor with the frames' intrinsics and depth unit) and the
SDK's `recorder` writes what the device streams, as the RealSense Viewer does:
a ROS 2 `.db3` file that `RealSenseSource` and every librealsense tool play. So a
recording of real frames from another camera, or from a user's folder, can be
replayed as if a RealSense camera were plugged in. Amplitude, where the frames
have one, becomes a 16-bit infrared stream.
"""

from __future__ import annotations

import time
from collections.abc import Iterable
from pathlib import Path

import numpy as np

from perception.errors import PerceptionError
from perception.sources.frame import DepthFrame
from perception.sources.rs_sdk import realsense


def _stream(rs, kind, index: int, fmt, bpp: int, k, fps: int):
    intr = rs.intrinsics()
    intr.width, intr.height = k.width, k.height
    intr.fx, intr.fy, intr.ppx, intr.ppy = k.fx, k.fy, k.cx, k.cy
    intr.model, intr.coeffs = rs.distortion.none, [0.0] * 5
    vs = rs.video_stream()
    vs.type, vs.index, vs.uid = kind, index, index
    vs.width, vs.height, vs.fps, vs.bpp, vs.fmt = k.width, k.height, fps, bpp, fmt
    vs.intrinsics = intr
    return vs


def _frame(rs, pixels: np.ndarray, profile, number: int, stamp_ms: float):
    f = rs.software_video_frame()
    f.pixels = np.ascontiguousarray(pixels)
    f.bpp = pixels.dtype.itemsize
    f.stride = pixels.shape[1] * pixels.dtype.itemsize
    f.timestamp = stamp_ms
    f.domain = rs.timestamp_domain.hardware_clock
    f.frame_number = number
    f.profile = profile
    return f


def write_realsense(frames: Iterable[DepthFrame], path: Path, depth_unit_m: float = 0.001,
                    fps: float = 30.0, paced: bool = False) -> int:
    """Write `frames` as a RealSense `.db3` recording; returns the number written.

    Depth is stored as the camera stores it: 16-bit counts of `depth_unit_m`
    (1 mm for D400 cameras, 1/8000 m for the SR300/SR305). Readings beyond
    65535 units are written as no reading. The file's timing is when the
    frames were written: `paced=True` writes them at their stamps' spacing, so
    a real-time playback runs at the recorded speed (otherwise as fast as written).
    """
    rs = realsense()
    path = Path(path)
    if path.suffix.lower() != ".db3":
        raise PerceptionError(f"{path}: librealsense records .db3 files; name it *.db3")
    if not depth_unit_m > 0:
        raise PerceptionError(f"depth unit must be > 0 m, got {depth_unit_m}")
    path.parent.mkdir(parents=True, exist_ok=True)
    it = iter(frames)
    first = next(it, None)
    if first is None:
        raise PerceptionError("no frames to write")
    k = first.intrinsics
    dev = rs.software_device()
    sensor = dev.add_sensor("Depth")
    depth = sensor.add_video_stream(_stream(rs, rs.stream.depth, 0, rs.format.z16, 2, k, round(fps)))
    sensor.add_read_only_option(rs.option.depth_units, float(depth_unit_m))
    profiles = [depth]
    ir = None
    if first.amplitude is not None:
        ir = sensor.add_video_stream(_stream(rs, rs.stream.infrared, 1, rs.format.y16, 2, k, round(fps)))
        profiles.append(ir)
    dev.create_matcher(rs.matchers.dlr)
    recorder = rs.recorder(str(path), dev)
    queue = rs.frame_queue(16)
    sensor.open(profiles)
    sensor.start(queue)
    n = 0
    t_wall0 = None
    try:
        for n, frame in enumerate(_chain(first, it), start=1):
            if frame.intrinsics != k:
                raise PerceptionError(f"{frame.source}: intrinsics differ from the first frame's")
            d = np.nan_to_num(frame.depth, nan=0.0, posinf=0.0) / depth_unit_m
            raw = np.where((d > 0) & (d < 65535.5), np.rint(d), 0).astype(np.uint16)
            stamp_ms = frame.stamp_ns / 1e6
            if paced:
                t_wall0 = time.perf_counter() - stamp_ms / 1e3 if t_wall0 is None else t_wall0
                time.sleep(max(0.0, t_wall0 + stamp_ms / 1e3 - time.perf_counter()))
            sensor.on_video_frame(_frame(rs, raw, depth.as_video_stream_profile(), n, stamp_ms))
            sent = 1
            if ir is not None and frame.amplitude is not None:
                amp = np.clip(np.nan_to_num(frame.amplitude), 0, 65535).astype(np.uint16)
                sensor.on_video_frame(_frame(rs, amp, ir.as_video_stream_profile(), n, stamp_ms))
                sent = 2
            for _ in range(sent):  # through the recorder (it wraps the sensor) before the next
                ok, _f = queue.try_wait_for_frame(10_000)
                if not ok:
                    raise PerceptionError(f"{path}: the SDK did not take frame {n} within 10 s")
    finally:
        sensor.stop()
        sensor.close()
        del recorder  # the file is finished when the recorder goes
    written = recorded_depth_frames(path)
    if written != n:
        raise PerceptionError(f"{path}: the SDK's recorder wrote {written} of {n} depth frames")
    return n


def recorded_depth_frames(path: Path) -> int:
    """Depth images in a .db3 recording (the ROS 2 bag's messages table, read with sqlite)."""
    import sqlite3

    con = sqlite3.connect(f"file:{path}?mode=ro", uri=True)
    try:
        (count,) = con.execute(
            "SELECT COUNT(*) FROM messages m JOIN topics t ON m.topic_id = t.id "
            "WHERE t.name LIKE '%/Depth_0/image/data%'").fetchone()
    except sqlite3.DatabaseError as exc:
        raise PerceptionError(f"{path}: not a RealSense .db3 recording: {exc}") from exc
    finally:
        con.close()
    return int(count)


def _chain(first: DepthFrame, rest):
    yield first
    yield from rest
