"""Depth frames from an Intel RealSense camera, live or from a recording of one.

`RealSenseSource("")` opens the first camera connected, `RealSenseSource("123456")`
the one with that serial number, `RealSenseSource("take.db3")` (or an older `.bag`)
plays a recording made by librealsense (the RealSense Viewer, `rs-record`, or
`gesturearm export realsense`). The depth unit and the intrinsics come from the SDK;
the infrared stream, where the camera has one, becomes the frame's amplitude.

Live frames go through a one-frame queue: when perception falls behind, the older
frame is dropped rather than queued, so perception always works on the newest one.
Drops are counted from the gaps in the camera's frame numbers (`dropped`). A
recording plays as fast as it is read (every frame, `realtime=False`) or at the
speed it was recorded (`realtime=True`, dropping like a live camera).

Stamps: the camera's own clock. Global or system time (the default of D400 cameras)
is nanoseconds since the epoch. A live camera on its hardware clock is stamped with
the host's clock at arrival; a recording on one counts from its first frame, as a
recorded stack does.
"""

from __future__ import annotations

import time
from collections.abc import Iterator
from pathlib import Path

import numpy as np

from perception.errors import PerceptionError
from perception.sources.frame import DepthFrame, Intrinsics
from perception.sources.rs_sdk import realsense

RECORDING_SUFFIXES = (".db3", ".bag")


def is_recording(spec: str) -> bool:
    """Whether a `realsense:` argument names a recording (not a serial number)."""
    return Path(spec).suffix.lower() in RECORDING_SUFFIXES or Path(spec).is_file()


class RealSenseSource:
    """Depth frames of a RealSense camera or recording; iterate it for `DepthFrame`s."""

    def __init__(self, spec: str = "", fps: float = 30.0, size: tuple[int, int] | None = None,
                 realtime: bool = False, T_world_camera: np.ndarray | None = None,
                 timeout_s: float = 5.0, max_frames: int = 0):
        """Open the camera or the recording (errors here, not mid-stream).

        Args:
            spec: "" (the first camera), a serial number, or a .db3/.bag recording.
            fps: a live camera's rate (a recording keeps its own).
            size: a live camera's depth (width, height); None: the camera's default.
            realtime: a recording plays at its recorded speed, dropping frames like a camera.
            T_world_camera: the camera's pose in the world (4x4); None: camera frame only.
            timeout_s: a live camera that sends nothing this long ends the stream.
            max_frames: stop after this many frames (0: until the recording ends or never).
        """
        self.rs = realsense()
        self.spec = spec
        self.recording = is_recording(spec) if spec else False
        if self.recording and not Path(spec).is_file():
            raise PerceptionError(f"no RealSense recording at {spec}")
        self.fps = float(fps)
        self.size = size
        self.realtime = realtime or not self.recording
        self.timeout_ms = int(timeout_s * 1000)
        self.max_frames = int(max_frames)
        self.T = np.eye(4) if T_world_camera is None else np.asarray(T_world_camera, dtype=float)
        self.frame_id = "camera" if T_world_camera is None else "world"
        self.skipped, self.dropped = 0, 0
        self.errors: list[str] = []
        self.camera: dict = {}
        self._pipe = None
        self._open()

    def _config(self):
        rs = self.rs
        cfg = rs.config()
        if self.recording:
            cfg.enable_device_from_file(str(self.spec), repeat_playback=False)
            return cfg
        devices = rs.context().query_devices()
        serials = [d.get_info(rs.camera_info.serial_number) for d in devices]
        if not serials:
            raise PerceptionError("no RealSense camera found: is it plugged in (USB 3), and may this "
                                  "user open it (udev rules, see librealsense's docs)? An SR300/SR305 "
                                  "or L515 is not seen by pyrealsense2 2.55+ (the last to support "
                                  "them: 2.50 and 2.54)")
        if self.spec and self.spec not in serials:
            raise PerceptionError(f"no RealSense camera with serial {self.spec}; connected: "
                                  f"{', '.join(serials)}")
        cfg.enable_device(self.spec or serials[0])
        w, h = self.size or (0, 0)
        cfg.enable_stream(rs.stream.depth, w, h, rs.format.z16, int(self.fps))
        dev = devices[serials.index(self.spec or serials[0])]
        has_ir = any(p.stream_type() == rs.stream.infrared for s in dev.query_sensors()
                     for p in s.get_stream_profiles())
        if has_ir:
            cfg.enable_stream(rs.stream.infrared, 1, w, h, rs.format.y8, int(self.fps))
        return cfg

    def _open(self) -> None:
        rs = self.rs
        cfg = self._config()
        self._pipe = rs.pipeline()
        self._queue = rs.frame_queue(1, keep_frames=True) if self.realtime else None
        try:
            if self.recording:  # not real time from the first frame: set on the device the config
                # resolves to, before start (set after it, a busy machine loses the frames the
                # playback sent meanwhile at its recorded speed)
                cfg.resolve(rs.pipeline_wrapper(self._pipe)).get_device().as_playback() \
                    .set_real_time(self.realtime)
            profile = (self._pipe.start(cfg, self._queue) if self._queue is not None
                       else self._pipe.start(cfg))
        except RuntimeError as exc:
            raise PerceptionError(f"RealSense {self.spec or 'camera'}: cannot start: {exc}") from exc
        dev = profile.get_device()
        if self.recording:
            self._playback = dev.as_playback()
            self._playback.set_real_time(self.realtime)
        depth = [s for s in profile.get_streams() if s.stream_type() == rs.stream.depth]
        if not depth:
            self.close()
            raise PerceptionError(f"RealSense {self.spec or 'camera'}: no depth stream")
        vp = depth[0].as_video_stream_profile()
        k = vp.get_intrinsics()
        try:
            unit = float(dev.first_depth_sensor().get_depth_scale())
        except RuntimeError as exc:
            self.close()
            raise PerceptionError(f"RealSense {self.spec or 'camera'}: no depth unit: {exc}") from exc
        if self.recording:
            self.fps = float(vp.fps()) or self.fps
        self.camera = {"fx": k.fx, "fy": k.fy, "cx": k.ppx, "cy": k.ppy, "depth_unit_m": unit,
                       "fps": self.fps, "model": str(k.model),
                       "name": (dev.get_info(rs.camera_info.name)
                                if dev.supports(rs.camera_info.name) else "")}
        self.intrinsics = Intrinsics(float(k.fx), float(k.fy), float(k.ppx), float(k.ppy),
                                     int(k.width), int(k.height))
        self.shape = (int(k.height), int(k.width))

    def _next(self):
        for _ in range(12 if self.recording else 1):  # a recording ends when its playback stops,
            if self._queue is not None:  # not when a busy machine keeps a frame back a while
                ok, frames = self._queue.try_wait_for_frame(self.timeout_ms)
                frames = frames.as_frameset() if ok else None
            else:
                ok, frames = self._pipe.try_wait_for_frames(self.timeout_ms)
            if ok:
                return frames
            if self.recording and self._playback.current_status() == self.rs.playback_status.stopped:
                return None
        if self.recording:
            self.errors.append(f"the playback sent nothing for {12 * self.timeout_ms} ms; ended")
        return None

    def __iter__(self) -> Iterator[DepthFrame]:
        rs = self.rs
        unit = np.float32(self.camera["depth_unit_m"])
        last_number, t0, n = None, None, 0
        try:
            while self._pipe is not None and not (self.max_frames and n >= self.max_frames):
                fs = self._next()
                if fs is None:
                    if not self.recording:
                        self.errors.append(f"no frame from the camera in {self.timeout_ms} ms")
                    break
                d = fs.get_depth_frame()
                if not d:
                    self.skipped += 1
                    self.errors.append("a frameset without depth")
                    continue
                number = d.get_frame_number()
                if last_number is not None and number > last_number + 1:
                    self.dropped += number - last_number - 1
                last_number = number
                raw = np.asanyarray(d.get_data())
                if raw.shape != self.shape:
                    self.skipped += 1
                    self.errors.append(f"frame {number}: size {raw.shape[::-1]} differs from the "
                                       f"stream's {self.shape[::-1]}")
                    continue
                ts = d.get_timestamp()
                if d.get_frame_timestamp_domain() != rs.timestamp_domain.hardware_clock:
                    stamp = round(ts * 1e6)
                elif not self.recording:  # a camera's own clock: the host's at arrival instead
                    stamp = time.time_ns()
                else:
                    t0 = ts if t0 is None else t0
                    stamp = round((ts - t0) * 1e6)
                ir = fs.get_infrared_frame()
                amp = np.asanyarray(ir.get_data()).astype(np.float32) if ir else None
                if amp is not None and amp.shape != raw.shape:
                    amp = None
                n += 1
                yield DepthFrame(raw.astype(np.float32) * unit, self.intrinsics, self.T, stamp, amp,
                                 self.frame_id, f"{self.spec or 'realsense'}#{number}")
        finally:
            self.close()

    def close(self) -> None:
        """Stop the camera or the playback (idempotent)."""
        if self._pipe is not None:
            pipe, self._pipe = self._pipe, None
            try:
                pipe.stop()
            except RuntimeError:
                pass
