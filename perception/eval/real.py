"""Perception on real recordings with hand truth (`gesturearm eval perception --real DIR`).

Every recording in DIR (`NAME.npz` or a PNG folder `NAME/`, with `NAME.hands.json`
beside it, `perception.sources.truth`) runs through the default perception, frame by
frame, as a live stream. Per recording and pooled:

- `detection_10cm`, `detection_5cm`: of the true hands that are raised above the spine
  joint or held 25 cm or more in front of it (hands down at the side are not counted:
  nobody steers with them), the share with a detected hand that close;
- `false_hands_per_frame`: detected hands more than 20 cm from every true hand, over the
  judged frames (`frames`; a frame without truth, `frames_unjudged`, judges nothing);
- `centre_err_mm` {p50, p95}: from each counted true hand to the nearest detected hand,
  over those found within 10 cm (the truth's own error included);
- `frames`, `hands` (counted true hands), `ms_per_frame` {p50, p99};
- `truth_on_person`: the share of counted true hands that lie on the person's depth (a
  reading within 10 cm of the truth's range within 4 px of where it projects): a skeleton's
  hand joint off the person (Kinect v1's tracking fails on crossed arms and fast swings)
  cannot be found by anything that looks at the depth; `detection_10cm_on_person` is the
  detection over those alone, beside (not instead of) `detection_10cm`.

Tables by action and subject (from names like `a03_s1_t1`), the worst recordings, and a
PNG of missed hands and false hands drawn on the depth.
"""

from __future__ import annotations

import re
import time
from collections import defaultdict
from pathlib import Path

import numpy as np

from perception.errors import PerceptionError
from perception.sources.recorded import RecordedSource
from perception.sources.truth import SIDES, read_truth, truth_path

FOUND_M, CLOSE_M, FALSE_M, FORWARD_M = 0.10, 0.05, 0.20, 0.25
ON_PERSON_M, ON_PERSON_PX = 0.10, 4
NAME = re.compile(r"a(\d+)_s(\d+)_t(\d+)")


def find_recordings(root: Path) -> list[Path]:
    """The recordings under `root` that have hand truth beside them."""
    root = Path(root)
    if not root.is_dir():
        raise PerceptionError(f"{root}: no such folder of recordings")
    recs = sorted(p for p in root.iterdir() if truth_path(p).is_file()
                  and (p.suffix == ".npz" or (p.is_dir() and any(p.glob("*.png")))))
    if not recs:
        raise PerceptionError(f"{root}: no recording (NAME.npz or NAME/ of PNGs) with NAME.hands.json "
                              "beside it; `gesturearm import utdmhad SRC DST` makes such a folder")
    return recs


def counted(hand: np.ndarray, spine: np.ndarray) -> np.ndarray:
    """Which true hands (frames, 3) count: known, and above the spine or >= 25 cm before it
    (camera frame: y down, z forward; a hand with no spine joint counts when known).
    """
    known = np.all(np.isfinite(hand), axis=1)
    no_spine = ~np.all(np.isfinite(spine), axis=1)
    raised = hand[:, 1] < spine[:, 1]
    forward = spine[:, 2] - hand[:, 2] >= FORWARD_M
    return known & (no_spine | raised | forward)


def on_person(depth: np.ndarray, intrinsics, p: np.ndarray) -> bool:
    """Whether a true hand `p` (camera frame) lies on the depth image: a reading within
    `ON_PERSON_M` of its range within `ON_PERSON_PX` of its projection.
    """
    u, v = intrinsics.project(p)
    if not (np.isfinite(u) and np.isfinite(v)):
        return False
    h, w = depth.shape
    r, c = int(round(v)), int(round(u))
    win = depth[max(r - ON_PERSON_PX, 0):max(min(r + ON_PERSON_PX + 1, h), 0),
                max(c - ON_PERSON_PX, 0):max(min(c + ON_PERSON_PX + 1, w), 0)]
    return bool(np.any(np.abs(win[np.isfinite(win) & (win > 0)] - p[2]) < ON_PERSON_M))


def run_recording(path: Path, perception) -> dict:
    """One recording through `perception` (reset first): per-frame detections against the truth."""
    truth = read_truth(truth_path(path))
    src = RecordedSource(path)
    perception.reset()
    rows, ms, misses, falses, person = [], [], [], [], []
    unjudged = 0
    for i, frame in enumerate(src):
        if i >= len(truth):
            break
        t0 = time.perf_counter()
        res = perception.process(frame)
        ms.append((time.perf_counter() - t0) * 1e3)
        if not truth.judged[i]:
            unjudged += 1
            continue
        found = [h.p_camera for h in res.hands.values() if h.detected]
        true = [truth.hand(s)[i] for s in SIDES if np.all(np.isfinite(truth.hand(s)[i]))]
        for p in found:
            if not true or min(np.linalg.norm(p - t) for t in true) > FALSE_M:
                falses.append((i, p))
        for s in SIDES:
            t = truth.hand(s)[i]
            if not counted(t[None], truth.spine[i][None])[0]:
                continue
            d = min((float(np.linalg.norm(p - t)) for p in found), default=np.inf)
            rows.append(d)
            person.append(on_person(frame.depth, frame.intrinsics, t))
            if d > FOUND_M:
                misses.append((i, t))
    d = np.array(rows)
    hit = d <= FOUND_M
    on = np.array(person, dtype=bool)
    return {"name": path.stem, "frames": len(ms) - unjudged, "frames_unjudged": unjudged,
            "hands": len(d), "on_person": int(on.sum()),
            "found_on_person": int((hit & on).sum()),
            "found_10cm": int(hit.sum()), "found_5cm": int((d <= CLOSE_M).sum()), "false_hands": len(falses),
            "errors_m": d[hit].tolist(), "ms": ms, "skipped": src.skipped,
            "_misses": misses, "_falses": falses, "_path": path}


def summary(runs: list[dict]) -> dict:
    """The documented figures of one or more recordings' results, pooled."""
    hands = sum(r["hands"] for r in runs)
    frames = sum(r["frames"] for r in runs)
    err = np.concatenate([r["errors_m"] for r in runs] + [np.zeros(0)]) * 1e3
    ms = np.concatenate([r["ms"] for r in runs] + [np.zeros(0)])

    def pct(a, q):
        return round(float(np.percentile(a, q)), 1) if len(a) else None

    def share(key, n):
        return round(sum(r.get(key, 0) for r in runs) / n, 4) if n else None

    return {"detection_10cm": share("found_10cm", hands), "detection_5cm": share("found_5cm", hands),
            "false_hands_per_frame": share("false_hands", frames),
            "centre_err_mm": {"p50": pct(err, 50), "p95": pct(err, 95)}, "frames": frames,
            "frames_unjudged": sum(r.get("frames_unjudged", 0) for r in runs), "hands": hands,
            "ms_per_frame": {"p50": pct(ms, 50), "p99": pct(ms, 99)},
            "truth_on_person": share("on_person", hands),
            "detection_10cm_on_person": share("found_on_person", sum(r.get("on_person", 0) for r in runs))}


def _group(runs: list[dict], key: int) -> dict[str, dict]:
    groups: dict[str, list[dict]] = defaultdict(list)
    for r in runs:
        m = NAME.search(r["name"])
        groups[(f"a{int(m[1]):02d}", f"s{m[2]}")[key] if m else r["name"]].append(r)
    return {k: summary(v) for k, v in sorted(groups.items())}


def evaluate_real(root: Path, perception, progress=None) -> dict:
    """Every recording under `root` through `perception`: per recording, pooled, by action and
    subject, and the worst recordings.
    """
    recs = find_recordings(root)
    runs = [run_recording(p, perception) for p in (progress(recs) if progress else recs)]
    per = [{"recording": r["name"], **summary([r])} for r in runs]
    worst = sorted(per, key=lambda r: (r["detection_10cm"] if r["detection_10cm"] is not None else 2.0,
                                       -(r["false_hands_per_frame"] or 0)))[:8]
    return {"root": str(root), "pooled": summary(runs), "by_action": _group(runs, 0),
            "by_subject": _group(runs, 1), "worst": worst, "recordings": per, "_runs": runs}


def draw_misses(result: dict, path: Path, n: int = 6) -> Path | None:
    """A PNG of the worst recordings' frames: missed true hands (red rings) and false hands
    (blue crosses) on the depth image.
    """
    import cv2

    from perception.draw import depth_to_bgr

    runs = {r["name"]: r for r in result["_runs"]}
    tiles = []
    for w in result["worst"][:n]:
        r = runs[w["recording"]]
        events = r["_misses"] + r["_falses"]
        if not events:
            continue
        i = max(set(e[0] for e in events), key=lambda k: sum(e[0] == k for e in events))
        src = RecordedSource(r["_path"])
        frame = next(f for k, f in enumerate(src) if k == i)
        img = cv2.resize(depth_to_bgr(frame.depth, 1.5, 4.0), None, fx=2, fy=2,
                         interpolation=cv2.INTER_NEAREST)
        k = frame.intrinsics
        for j, p in r["_misses"]:
            if j == i:
                u, v = k.project(p)
                cv2.circle(img, (int(2 * u), int(2 * v)), 12, (0, 0, 255), 2)
        for j, p in r["_falses"]:
            if j == i:
                u, v = k.project(p)
                cv2.drawMarker(img, (int(2 * u), int(2 * v)), (255, 120, 0), cv2.MARKER_TILTED_CROSS, 16, 2)
        cv2.putText(img, f"{r['name']} frame {i}", (6, 18), cv2.FONT_HERSHEY_SIMPLEX, 0.5, (0, 255, 255), 1)
        tiles.append(img)
    if not tiles:
        return None
    while len(tiles) % 3:
        tiles.append(np.zeros_like(tiles[0]))
    grid = np.vstack([np.hstack(tiles[i:i + 3]) for i in range(0, len(tiles), 3)])
    Path(path).parent.mkdir(parents=True, exist_ok=True)
    if not cv2.imwrite(str(path), grid):
        raise PerceptionError(f"could not write {path}")
    return path


def markdown(result: dict) -> str:
    """Tables for people: pooled, by subject, by action, the worst recordings."""
    def row(name, s):
        return (f"| {name} | {s['detection_10cm']} | {s['detection_5cm']} | {s['false_hands_per_frame']} | "
                f"{s['centre_err_mm']['p50']} / {s['centre_err_mm']['p95']} | {s['hands']} | {s['frames']} | "
                f"{s['ms_per_frame']['p50']} / {s['ms_per_frame']['p99']} | {s['truth_on_person']} | "
                f"{s['detection_10cm_on_person']} |")
    head = ["| | found within 10 cm | within 5 cm | false hands / frame | centre error p50 / p95 [mm] | "
            "hands | frames | ms p50 / p99 | truth on the person | found within 10 cm of those |",
            "| --- | --- | --- | --- | --- | --- | --- | --- | --- | --- |"]
    out = [f"## Real recordings: {result['root']}", "", *head, row("**pooled**", result["pooled"]), "",
           "### By subject", "", *head, *(row(k, v) for k, v in result["by_subject"].items()), "",
           "### By action", "", *head, *(row(k, v) for k, v in result["by_action"].items()), "",
           "### Worst recordings", "", *head, *(row(w["recording"], w) for w in result["worst"]), ""]
    return "\n".join(out)


def public(result: dict) -> dict:
    """The result without the per-frame internals (what goes into the JSON)."""
    return {k: v for k, v in result.items() if not k.startswith("_")}
