"""Pictures of what perception saw: depth image with the tracked hands, routes and posture."""

from __future__ import annotations

from pathlib import Path

import cv2
import numpy as np

from perception.sources.frame import DepthFrame

COLOURS = {"left": (255, 120, 0), "right": (0, 80, 255)}  # BGR


def depth_to_bgr(depth: np.ndarray, near: float = 0.5, far: float = 3.5) -> np.ndarray:
    """Greyscale depth (near = bright), no reading = black."""
    v = np.clip((np.nan_to_num(depth) - near) / (far - near), 0, 1)
    img = (255 * (1 - v) * (np.nan_to_num(depth) > 0)).astype(np.uint8)
    return cv2.cvtColor(img, cv2.COLOR_GRAY2BGR)


def draw_result(frame: DepthFrame, result, scale: int = 2, truth=None) -> np.ndarray:
    """The frame with each tracked hand's pixels, centre, posture and route drawn on it."""
    img = depth_to_bgr(frame.depth)
    k = frame.intrinsics
    T_cw = np.linalg.inv(frame.T_world_camera) if frame.frame_id != "camera" else np.eye(4)
    for side, h in result.hands.items():
        if not h.detected:
            continue
        rr, cc = h.pixels
        img[rr, cc] = (0.5 * img[rr, cc] + 0.5 * np.array(COLOURS[side])).astype(np.uint8)
    img = cv2.resize(img, (k.width * scale, k.height * scale), interpolation=cv2.INTER_NEAREST)

    def px(p_world):
        pc = T_cw[:3, :3] @ p_world + T_cw[:3, 3]
        u, v = k.project(pc)
        return int(round((u + 0.5) * scale)), int(round((v + 0.5) * scale))

    if result.head_world is not None:
        head = result.head_world
        cv2.drawMarker(img, px(head), (0, 255, 255), cv2.MARKER_CROSS, 10, 1)
    for side, h in result.hands.items():
        if not h.detected:
            continue
        c = COLOURS[side]
        if result.head_world is not None:
            R_wc = frame.T_world_camera[:3, :3] if frame.frame_id != "camera" else np.eye(3)
            pts = [px(result.head_world + r) for r in h.route]
            pts = [px(result.head_world)] + pts
            cv2.polylines(img, [np.array(pts, np.int32)], False, c, 1)
            _ = R_wc
        cv2.circle(img, px(h.p_world), 4, c, -1)
        cv2.putText(img, f"{side[0].upper()} {h.posture}", (px(h.p_world)[0] + 6, px(h.p_world)[1]),
                    cv2.FONT_HERSHEY_SIMPLEX, 0.4, c, 1, cv2.LINE_AA)
    if truth is not None:
        for t in truth.values():
            cv2.circle(img, px(t.centre), 6, (0, 255, 0), 1)
    return img


def example_grid(examples: list, path: Path, cols: int = 3) -> None:
    """A PNG grid of (rendered frame, result) examples, ground truth centres as green rings."""
    tiles = [draw_result(rf.frame, res, 2, rf.hands) for rf, res in examples]
    h = max(t.shape[0] for t in tiles)
    w = max(t.shape[1] for t in tiles)
    tiles = [cv2.copyMakeBorder(t, 0, h - t.shape[0], 0, w - t.shape[1], cv2.BORDER_CONSTANT)
             for t in tiles]
    while len(tiles) % cols:
        tiles.append(np.zeros_like(tiles[0]))
    rows = [np.hstack(tiles[i:i + cols]) for i in range(0, len(tiles), cols)]
    cv2.imwrite(str(path), np.vstack(rows))
