"""UTD-MHAD's Kinect v1 depth + skeleton recordings as recorded sources with hand truth.

`import_utdmhad(src, dst)` writes, for every depth recording that has its skeleton:

- `dst/aAA_sS_tT.npz`: the depth (frames, 240, 320) in millimetres with the intrinsics
  and the camera's pose (`RecordedSource` reads it);
- `dst/aAA_sS_tT.hands.json`: the skeleton's hands (and spine) per frame, camera frame
  (`perception.sources.truth`);
- `dst/camera.json`: the intrinsics and the pose, with how they were fitted and the
  fit's residuals.

UTD-MHAD gives no intrinsics, so they are fitted on the data: the skeleton's joints,
projected, must fall on the person's pixels at about their depth. The joints lie inside
the body, so a smaller focal length keeps them inside too; the fit takes the largest
focal length whose cost is within 1 % of the best (beyond it the hands and feet leave
the silhouette). One Kinect filmed every subject, so one fit serves all recordings.

The skeleton stream is not in step with the depth: the hands' joints fall on the person
best two frames late (depth frame i with skeleton frame i - 2; measured on the data, 12 %
of hand joints off the body unaligned, 3 % aligned), so the lag is fitted the same way
and the truth shifted by it; frames the skeleton does not cover get no truth.

The camera's pose comes from the floor: a plane fitted to every foot joint of every
recording, 5 cm below them (the foot joint stands above the sole). The world frame is
then the project's: z up, the floor at z = -0.75 m (`TrackerConfig.floor_z_m`), x the
camera's view direction along the floor. This is a calibration of the fixed camera
(as a user measures their camera's height and tilt), not the hands' truth.
"""

from __future__ import annotations

import json
import re
from collections.abc import Callable
from pathlib import Path

import cv2
import numpy as np

from perception.errors import PerceptionError
from perception.sources.truth import write_truth

# 0-based indices in UTD-MHAD's joint order (Skeleton_joint_order.txt)
HEAD, SPINE, LEFT_HAND, RIGHT_HAND, LEFT_FOOT, RIGHT_FOOT = 0, 2, 7, 11, 15, 19
SIZE = (240, 320)
NAME = re.compile(r"a(\d+)_s(\d+)_t(\d+)_depth\.mat$")
FOOT_ABOVE_FLOOR_M = 0.05
FLOOR_Z_M = -0.75


def _loadmat(path: Path, var: str) -> np.ndarray:
    from scipy.io import loadmat

    try:
        return np.asarray(loadmat(str(path))[var])
    except (OSError, ValueError, KeyError, NotImplementedError) as exc:
        raise PerceptionError(f"{path}: not a UTD-MHAD .mat with '{var}' ({exc})") from exc


def recordings(src: Path) -> list[tuple[str, Path, Path]]:
    """(name, depth .mat, skeleton .mat) of every depth recording under `src` with a skeleton."""
    src = Path(src)
    if not (src / "Depth").is_dir() or not (src / "Skeleton").is_dir():
        raise PerceptionError(f"{src}: expected UTD-MHAD's Depth/ and Skeleton/ folders")
    out = []
    for f in sorted((src / "Depth").iterdir()):
        m = NAME.search(f.name)
        skel = src / "Skeleton" / f.name.replace("_depth.mat", "_skeleton.mat")
        if m and skel.is_file():
            out.append((f"a{int(m[1]):02d}_s{m[2]}_t{m[3]}", f, skel))
    if not out:
        raise PerceptionError(f"{src}/Depth: no a*_s*_t*_depth.mat with a matching skeleton")
    return out


def read(depth_mat: Path, skeleton_mat: Path) -> tuple[np.ndarray, np.ndarray]:
    """(depth (n, 240, 320) uint16 [mm], joints (n, 20, 3) [m], camera frame: x right, y
    down, z forward), cut to the frames both have.
    """
    d = _loadmat(depth_mat, "d_depth")
    k = _loadmat(skeleton_mat, "d_skel")
    if d.ndim != 3 or d.shape[:2] != SIZE or k.ndim != 3 or k.shape[:2] != (20, 3):
        raise PerceptionError(f"{depth_mat}: depth {d.shape} / skeleton {k.shape}, expected "
                              f"(240, 320, n) and (20, 3, n)")
    n = min(d.shape[2], k.shape[2])
    depth = np.ascontiguousarray(d[:, :, :n].transpose(2, 0, 1)).astype(np.uint16)
    joints = k[:, :, :n].transpose(2, 0, 1).astype(float) * np.array([1.0, -1.0, 1.0])  # Kinect: y up
    return depth, joints


def fit_intrinsics(samples: list[tuple[np.ndarray, np.ndarray]], f_range=(270.0, 300.0),
                   c_range=((150.0, 170.0), (108.0, 130.0))) -> dict:
    """Fx = fy, cx, cy [px] from (depth frame [mm], joints [m]) samples, with the residuals:
    `joints_off_body_px` (mean distance of a projected joint to the person's pixels) and
    `depth_minus_joint_m` (median depth at a projected joint minus its z).
    """
    dt = np.stack([cv2.distanceTransform((d == 0).astype(np.uint8), cv2.DIST_L2, 5) for d, _ in samples])
    D = np.stack([d for d, _ in samples]).astype(float) / 1000.0
    P = np.stack([j for _, j in samples])
    F = np.arange(len(P))[:, None]
    Z = P[..., 2]

    def cost(f, cx, cy):
        u, v = _project({"fx": f, "fy": f, "cx": cx, "cy": cy}, P)
        u, v = np.clip(u, 0, SIZE[1] - 1), np.clip(v, 0, SIZE[0] - 1)
        d = D[F, v, u]
        dz = np.where(d > 0, np.minimum(np.abs(d - (Z - 0.05)), 0.3), 0.3)
        return float(dt[F, v, u].mean() + 20 * dz.mean()), float(dt[F, v, u].mean()), d, Z

    best_per_f = {}
    for f in np.arange(f_range[0], f_range[1] + 0.5, 1.0):
        best_per_f[float(f)] = min((cost(f, cx, cy)[0], cx, cy)
                                   for cx in np.arange(c_range[0][0], c_range[0][1] + 0.5, 1.0)
                                   for cy in np.arange(c_range[1][0], c_range[1][1] + 0.5, 1.0))
    lowest = min(c for c, _, _ in best_per_f.values())
    f = max(f for f, (c, _, _) in best_per_f.items() if c <= 1.01 * lowest)
    _, cx, cy = best_per_f[f]
    c, off_px, d, z = cost(f, cx, cy)
    return {"fx": f, "fy": f, "cx": float(cx), "cy": float(cy),
            "fit": {"samples": len(samples), "joints": int(P.shape[0] * P.shape[1]),
                    "cost": round(c, 4), "joints_off_body_px": round(off_px, 3),
                    "depth_minus_joint_m": round(float(np.median((d - z)[d > 0])), 4),
                    "focal_range_within_1pct_px": [min(f_ for f_, (c_, _, _) in best_per_f.items()
                                                       if c_ <= 1.01 * lowest), f]}}


def _project(cam: dict, p: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    u = np.rint(cam["fx"] * p[..., 0] / p[..., 2] + cam["cx"]).astype(int)
    v = np.rint(cam["fy"] * p[..., 1] / p[..., 2] + cam["cy"]).astype(int)
    return u, v


def fit_lag(data: list[tuple[np.ndarray, np.ndarray]], cam: dict, lags=range(-6, 7)) -> dict:
    """The skeleton frame that goes with depth frame i is i + lag: the lag at which the
    hands' joints fall on the person's pixels most often, over (depth, joints) recordings.
    """
    off = {lag: [] for lag in lags}
    for depth, joints in data:
        dt = np.stack([cv2.distanceTransform((d == 0).astype(np.uint8), cv2.DIST_L2, 5) for d in depth])
        u, v = _project(cam, joints[:, [LEFT_HAND, RIGHT_HAND]])
        for lag in lags:
            i = np.arange(max(0, -lag), min(len(depth), len(joints) - lag))
            uu, vv = u[i + lag], v[i + lag]
            ok = (uu >= 0) & (uu < SIZE[1]) & (vv >= 0) & (vv < SIZE[0])
            off[lag] += list(np.where(ok, dt[i[:, None], np.clip(vv, 0, SIZE[0] - 1),
                                             np.clip(uu, 0, SIZE[1] - 1)], 99.0).ravel())
    share = {lag: float(np.mean(np.array(v) > 3.0)) for lag, v in off.items() if v}
    best = min(share, key=share.get)
    return {"skeleton_lag_frames": int(best), "hands_off_body_aligned": round(share[best], 4),
            "hands_off_body_unaligned": round(share.get(0, float("nan")), 4)}


def shifted(a: np.ndarray, lag: int, n: int) -> np.ndarray:
    """Rows i + lag of `a` for i in 0..n-1, NaN where `a` has none."""
    out = np.full((n, *a.shape[1:]), np.nan)
    i = np.arange(n)
    ok = (i + lag >= 0) & (i + lag < len(a))
    out[ok] = a[i[ok] + lag]
    return out


def floor_pose(feet: np.ndarray) -> tuple[np.ndarray, dict]:
    """T_world_camera from foot joints (n, 3) [m], camera frame: a plane fitted to them,
    `FOOT_ABOVE_FLOOR_M` below is the floor at z = FLOOR_Z_M; with the fit's residual.
    """
    A = np.c_[feet[:, 0], feet[:, 2], np.ones(len(feet))]
    (a, b, c), *_ = np.linalg.lstsq(A, feet[:, 1], rcond=None)  # y (down) = a x + b z + c
    down = np.array([-a, 1.0, -b]) / np.linalg.norm([-a, 1.0, -b])
    height = c / np.linalg.norm([-a, 1.0, -b]) + FOOT_ABOVE_FLOOR_M  # camera above the floor
    up = -down
    fwd = np.array([0.0, 0.0, 1.0]) - up[2] * up
    fwd /= np.linalg.norm(fwd)
    R_cw = np.stack([fwd, np.cross(up, fwd), up])  # rows: world axes in the camera frame
    T = np.eye(4)
    T[:3, :3] = R_cw
    T[:3, 3] = [0.0, 0.0, FLOOR_Z_M + height]
    resid = feet[:, 1] - A @ np.array([a, b, c])
    pitch = float(np.degrees(np.arcsin(np.clip(-fwd[1], -1.0, 1.0))))  # > 0: the camera looks down
    return T, {"camera_height_m": round(float(height), 4), "pitch_deg": round(pitch, 2),
               "foot_plane_residual_m": round(float(np.sqrt(np.mean(resid ** 2))), 4), "feet": len(feet)}


def calibrate(data: list[tuple[str, np.ndarray, np.ndarray]]) -> dict:
    """The camera of (name, depth, joints) recordings: intrinsics, skeleton lag and floor
    pose, each fitted as the module's docstring says, with their residuals.
    """
    def samples(lag):
        out = []
        for _, depth, joints in data:
            for i in np.linspace(max(0, -lag), min(len(depth), len(joints) - lag) - 1, 3).astype(int):
                out.append((depth[i], joints[i + lag]))
        return out[::max(1, len(out) // 240)]

    cam = fit_intrinsics(samples(0))
    sync = fit_lag([(d, j) for _, d, j in data[::4]], cam)
    cam = fit_intrinsics(samples(sync["skeleton_lag_frames"]))  # again, on frames in step
    sync = fit_lag([(d, j) for _, d, j in data[::4]], cam)
    T, floor = floor_pose(np.vstack([j[:, [LEFT_FOOT, RIGHT_FOOT]].reshape(-1, 3) for _, _, j in data]))
    return cam | {"depth_unit_m": 0.001, "fps": 30.0, "T_world_camera": T.round(6).tolist(),
                  "floor_fit": floor, "sync": sync, "fitted_on": [name for name, _, _ in data],
                  "source": "UTD-MHAD (Chen, Jafari, Kehtarnavaz, ICIP 2015), Kinect v1 at 320x240"}


def _subject(name: str) -> int:
    return int(name.split("_s")[1].split("_", maxsplit=1)[0])


def import_utdmhad(src: Path, dst: Path, progress: Callable | None = None, camera: dict | None = None,
                   subjects: set[int] | None = None) -> dict:
    """Write UTD-MHAD's depth recordings under `src` (of `subjects`, default all) as `.npz`
    stacks with hand truth into `dst` (see the module's docstring); `camera`: a calibration
    (another import's camera.json) to use instead of fitting one on these recordings, so
    that held-out subjects' truth stays out of it. Returns a summary.
    """
    recs = [r for r in recordings(src) if subjects is None or _subject(r[0]) in subjects]
    if not recs:
        raise PerceptionError(f"{src}: no recording of subjects {sorted(subjects or ())}")
    it = progress(recs) if progress else recs
    data = [(name, *read(dm, sm)) for name, dm, sm in it]
    cam = dict(camera) if camera is not None else calibrate(data)
    missing = [k for k in ("fx", "fy", "cx", "cy", "T_world_camera", "sync") if k not in cam]
    if missing:
        raise PerceptionError(f"the camera calibration lacks {missing} (give a camera.json an import wrote)")
    T, sync = np.asarray(cam["T_world_camera"], dtype=float), cam["sync"]
    dst = Path(dst)
    dst.mkdir(parents=True, exist_ok=True)
    (dst / "camera.json").write_text(json.dumps(cam, indent=1))
    for name, depth, skeleton in data:
        joints = shifted(skeleton, sync["skeleton_lag_frames"], len(depth))
        np.savez_compressed(dst / f"{name}.npz", depth=depth, fx=cam["fx"], fy=cam["fy"], cx=cam["cx"],
                            cy=cam["cy"], depth_unit_m=0.001, fps=30.0, T_world_camera=T)
        covered = np.all(np.isfinite(joints[:, HEAD]), axis=1)  # uncovered frames are not judged
        write_truth(dst / f"{name}.hands.json", joints[:, LEFT_HAND], joints[:, RIGHT_HAND],
                    joints[:, SPINE], source=f"UTD-MHAD {name}, Kinect v1 skeleton", tolerance_m=0.1,
                    judged=covered)
    return {"recordings": len(data), "frames": int(sum(len(d) for _, d, _ in data)),
            "intrinsics": {k: cam[k] for k in ("fx", "fy", "cx", "cy")}, "fit": cam.get("fit"),
            "floor": cam.get("floor_fit"), "sync": sync,
            "calibration_fitted_on": len(cam.get("fitted_on", [])),
            "out": str(dst)}
