"""Depth sources: recorded folders of 16-bit PNGs, .npz stacks, and the synthetic operator.

Recorded folder: `<n>.png` 16-bit depth images (sorted by their number) and a
`camera.json`: `{"fx", "fy", "cx", "cy", "depth_unit_m", optional
"T_world_camera" (4x4, row-major), optional "fps"}`. `.npz` stack: arrays
`depth` (n, h, w) in metres (or raw with `depth_unit_m`), optional
`amplitude`, `stamps_ns`, and the same intrinsics as scalars.

Bad input never crashes a stream: a missing or corrupt file, a wrong dtype or
size raise `PerceptionError` naming the file and the problem when the source
opens; a frame that turns out unreadable mid-stream is skipped and counted
(`skipped`), with the reason kept in `errors`.
"""

from __future__ import annotations

import json
import re
from collections.abc import Iterator
from pathlib import Path

import cv2
import numpy as np

from perception.errors import PerceptionError
from perception.sources.frame import DepthFrame, Intrinsics
from perception.sources.npz_frames import NpzFrames

# the SR305 recordings in ../shared/data/sr305 (their README): unit 1/8000 m, f = 476.007 px
SR305_CAMERA = {"fx": 476.007, "fy": 476.007, "cx": 313.683, "cy": 242.755,
                "depth_unit_m": 1.0 / 8000.0}


def _read_camera(folder: Path) -> dict:
    path = folder / "camera.json"
    if not path.is_file():
        raise PerceptionError(f"{folder}: no camera.json (fx, fy, cx, cy, depth_unit_m); "
                              "see `gesturearm perception --help`")
    try:
        cam = json.loads(path.read_text())
    except (OSError, json.JSONDecodeError) as exc:
        raise PerceptionError(f"{path}: not valid JSON: {exc}") from exc
    missing = [k for k in ("fx", "fy", "cx", "cy", "depth_unit_m") if k not in cam]
    if missing:
        raise PerceptionError(f"{path}: missing {', '.join(missing)}")
    for k in ("fx", "fy", "cx", "cy", "depth_unit_m"):
        if not isinstance(cam[k], (int, float)) or not np.isfinite(cam[k]) or (
                k not in ("cx", "cy") and cam[k] <= 0):
            raise PerceptionError(f"{path}: '{k}' must be a positive finite number, got {cam[k]!r}")
    return cam


def _pose(cam: dict, where: str) -> tuple[np.ndarray, str]:
    if "T_world_camera" not in cam:
        return np.eye(4), "camera"
    T = np.asarray(cam["T_world_camera"], dtype=float)
    if T.shape != (4, 4) or not np.all(np.isfinite(T)):
        raise PerceptionError(f"{where}: T_world_camera must be a 4x4 matrix of numbers")
    return T, "world"


class RecordedSource:
    """Frames of a recorded folder (PNG16 + camera.json) or an .npz stack."""

    def __init__(self, path: Path, camera: dict | None = None, fps: float = 30.0):
        self.path = Path(path)
        self.skipped = 0
        self.errors: list[str] = []
        if not self.path.exists():
            raise PerceptionError(f"no recording at {self.path}")
        if self.path.suffix == ".npz":
            self._open_npz(camera)
        else:
            self._open_folder(camera)
        self.fps = float(self.camera.get("fps", fps))

    def _open_folder(self, camera: dict | None) -> None:
        files = [p for p in self.path.iterdir() if p.suffix.lower() == ".png"]
        if not files:
            raise PerceptionError(f"{self.path}: no .png depth images")
        key = lambda p: (int(m.group()) if (m := re.search(r"\d+", p.stem)) else 0, p.name)  # noqa: E731
        self.files = sorted(files, key=key)
        self.camera = camera or _read_camera(self.path)
        first = self._load_png(self.files[0])
        self.shape = first.shape
        self.T, self.frame_id = _pose(self.camera, str(self.path / "camera.json"))
        self._npz = None

    def _open_npz(self, camera: dict | None) -> None:
        try:
            data = np.load(self.path)
            names = set(data.files)
        except (OSError, ValueError) as exc:
            raise PerceptionError(f"{self.path}: not an .npz with a 'depth' array: {exc}") from exc
        if "depth" not in names:
            raise PerceptionError(f"{self.path}: not an .npz with a 'depth' array (it has {sorted(names)})")
        depth = NpzFrames(self.path, "depth")  # frames streamed once each, not reloaded per frame
        if len(depth.shape) != 3:
            raise PerceptionError(f"{self.path}: 'depth' must be (frames, h, w), got {depth.shape}")
        self._amplitude = NpzFrames(self.path, "amplitude") if "amplitude" in names else None
        if self._amplitude is not None and self._amplitude.shape != depth.shape:
            raise PerceptionError(f"{self.path}: 'amplitude' {self._amplitude.shape} differs from 'depth' "
                                  f"{depth.shape}")
        self._stamps = data["stamps_ns"] if "stamps_ns" in names else None
        cam = dict(camera or {})
        for k in ("fx", "fy", "cx", "cy", "depth_unit_m", "fps"):
            if k in data and k not in cam:
                cam[k] = float(data[k])
        cam.setdefault("depth_unit_m", 1.0 if np.issubdtype(depth.dtype, np.floating) else 0.001)
        missing = [k for k in ("fx", "fy", "cx", "cy") if k not in cam]
        if missing:
            raise PerceptionError(f"{self.path}: intrinsics {', '.join(missing)} not in the file")
        self.camera = cam
        self._npz = depth
        self.files = list(range(depth.shape[0]))
        self.shape = depth.shape[1:]
        self.T, self.frame_id = _pose({k: data[k] for k in ("T_world_camera",) if k in data} | cam,
                                      str(self.path))

    def _load_png(self, path: Path) -> np.ndarray:
        img = cv2.imread(str(path), cv2.IMREAD_UNCHANGED)
        if img is None:
            raise PerceptionError(f"{path}: cannot be read as an image (missing or corrupt)")
        if img.ndim != 2 or img.dtype != np.uint16:
            raise PerceptionError(f"{path}: expected a 16-bit single-channel depth PNG, got "
                                  f"{img.dtype} with shape {img.shape}")
        return img

    @property
    def intrinsics(self) -> Intrinsics:
        """The camera intrinsics of this recording (from camera.json and the frame size)."""
        c = self.camera
        return Intrinsics(float(c["fx"]), float(c["fy"]), float(c["cx"]), float(c["cy"]),
                          int(self.shape[1]), int(self.shape[0]))

    def __len__(self) -> int:
        return len(self.files)

    def __iter__(self) -> Iterator[DepthFrame]:
        unit = float(self.camera["depth_unit_m"])
        k = self.intrinsics
        period_ns = round(1e9 / self.fps)
        if self._npz is not None:
            depths = iter(self._npz)
            amps = iter(self._amplitude) if self._amplitude is not None else None
        for i, f in enumerate(self.files):
            try:
                if self._npz is not None:
                    raw = next(depths)
                    amp = next(amps) if amps is not None else None
                    stamp = int(self._stamps[f]) if self._stamps is not None else i * period_ns
                    name = f"{self.path}[{f}]"
                else:
                    raw, amp, stamp, name = self._load_png(f), None, i * period_ns, str(f)
                    if raw.shape != self.shape:
                        raise PerceptionError(f"{f}: size {raw.shape[::-1]} differs from the "
                                              f"first frame's {self.shape[::-1]}")
                depth = raw.astype(np.float32) * unit
                yield DepthFrame(depth, k, self.T, stamp,
                                 None if amp is None else amp.astype(np.float32), self.frame_id,
                                 name)
            except PerceptionError as exc:
                self.skipped += 1
                self.errors.append(str(exc))
