"""The cell's messages as Foxglove's well-known schemas (what its 3D and Image panels draw).

- `image`: a BGR picture (the depth image with the tracked hands drawn) as `foxglove.RawImage`;
  `depth_image`: the depth itself as a 16-bit millimetre `RawImage` (`16UC1`).
- `hands_scene`: HandStates as spheres (green open palm, red fist, grey unknown) with a text.
- `arm_scene`: a RobotState's arm as a line through its points, the TCP, the status, and
  the workspace box.
- `arm_transforms`: link poses (from the arm's kinematics) as `foxglove.FrameTransforms`
  under `world`, so the 3D panel shows the arm's frames.

Positions are metres in the message's frame (`world`: x forward, z up, robot base);
stamps are the messages' own (ns since the epoch, or since the run began).
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
from foxglove.messages import (
    Color,
    CubePrimitive,
    Duration,
    FrameTransform,
    FrameTransforms,
    LinePrimitive,
    LinePrimitiveLineType,
    Point3,
    Pose,
    Quaternion,
    RawImage,
    SceneEntity,
    SceneUpdate,
    SpherePrimitive,
    TextPrimitive,
    Timestamp,
    Vector3,
)

from bridge.messages import HandState, RobotState

POSTURE_COLOURS = {"palm": (0.1, 0.8, 0.2), "fist": (0.9, 0.15, 0.1), "unknown": (0.6, 0.6, 0.6)}
STATUS_OK = ("ok", "hold")  # drawn orange; any other status red
LIFETIME = Duration(sec=0, nsec=500_000_000)  # an entity not refreshed in 0.5 s goes


def stamp(ns: int) -> Timestamp:
    """A Foxglove timestamp of nanoseconds."""
    ns = max(int(ns), 0)
    return Timestamp(sec=ns // 1_000_000_000, nsec=ns % 1_000_000_000)


def _pose(p: Sequence[float], q: Sequence[float] = (0.0, 0.0, 0.0, 1.0)) -> Pose:
    return Pose(position=Vector3(x=float(p[0]), y=float(p[1]), z=float(p[2])),
                orientation=Quaternion(x=float(q[0]), y=float(q[1]), z=float(q[2]), w=float(q[3])))


def _colour(rgb: Sequence[float], a: float = 1.0) -> Color:
    return Color(r=float(rgb[0]), g=float(rgb[1]), b=float(rgb[2]), a=float(a))


def image(bgr: np.ndarray, stamp_ns: int, frame_id: str = "camera") -> RawImage:
    """A BGR uint8 picture (h, w, 3) as a `bgr8` RawImage."""
    img = np.ascontiguousarray(bgr, dtype=np.uint8)
    h, w = img.shape[:2]
    return RawImage(timestamp=stamp(stamp_ns), frame_id=frame_id, width=w, height=h,
                    encoding="bgr8", step=3 * w, data=img.tobytes())


def depth_image(depth_m: np.ndarray, stamp_ns: int, frame_id: str = "camera") -> RawImage:
    """Metric depth (h, w) as a `16UC1` RawImage in millimetres (0: no reading)."""
    d = np.nan_to_num(np.asarray(depth_m, dtype=np.float64), nan=0.0, posinf=0.0, neginf=0.0)
    mm = np.clip(np.rint(d * 1000.0), 0, 65535).astype("<u2")
    h, w = mm.shape
    return RawImage(timestamp=stamp(stamp_ns), frame_id=frame_id, width=w, height=h,
                    encoding="16UC1", step=2 * w, data=mm.tobytes())


def hands_scene(hands: Sequence[HandState]) -> SceneUpdate:
    """The detected hands as spheres of their posture's colour, labelled."""
    entities = []
    for h in hands:
        if not h.detected:
            continue
        rgb = POSTURE_COLOURS.get(h.posture, POSTURE_COLOURS["unknown"])
        p = h.centre
        entities.append(SceneEntity(
            timestamp=stamp(h.stamp_ns), frame_id=h.frame_id, id=f"hand/{h.side}", lifetime=LIFETIME,
            spheres=[SpherePrimitive(pose=_pose(p, h.orientation), size=Vector3(x=0.08, y=0.08, z=0.08),
                                     color=_colour(rgb, 0.8))],
            texts=[TextPrimitive(pose=_pose((p[0], p[1], p[2] + 0.08)), billboard=True, font_size=14.0,
                                 scale_invariant=True, color=_colour((1, 1, 1)),
                                 text=f"{h.side}: {h.posture}")]))
    return SceneUpdate(entities=entities)


def arm_scene(state: RobotState, points: np.ndarray | None = None,
              workspace: tuple[Sequence[float], Sequence[float]] | None = None) -> SceneUpdate:
    """The arm as a polyline through `points` (n, 3) [m] (default: the state's own arm
    points), the TCP as a sphere, mode and status as a label, and the workspace box.
    """
    t = stamp(state.stamp_ns)
    pts = np.asarray(state.arm_points if points is None else points, dtype=float).reshape(-1, 3)
    ok = state.status in STATUS_OK
    rgb = (0.95, 0.55, 0.1) if ok else (0.9, 0.1, 0.1)
    arm = SceneEntity(
        timestamp=t, frame_id="world", id="arm", lifetime=LIFETIME,
        lines=[LinePrimitive(type=LinePrimitiveLineType.LineStrip, pose=_pose((0, 0, 0)), thickness=0.06,
                             scale_invariant=False, color=_colour(rgb, 0.9),
                             points=[Point3(x=float(x), y=float(y), z=float(z)) for x, y, z in pts])],
        spheres=[SpherePrimitive(pose=_pose(state.tcp_position, state.tcp_orientation),
                                 size=Vector3(x=0.04, y=0.04, z=0.04), color=_colour((0.2, 0.4, 1.0)))],
        texts=[TextPrimitive(pose=_pose(np.add(state.tcp_position, (0, 0, 0.12))), billboard=True,
                             font_size=14.0, scale_invariant=True, color=_colour((1, 1, 1)),
                             text=f"{state.mode} / {state.status}")])
    entities = [arm]
    if workspace is not None:
        lo, hi = np.asarray(workspace[0], float), np.asarray(workspace[1], float)
        size = hi - lo
        entities.append(SceneEntity(
            timestamp=t, frame_id="world", id="workspace", frame_locked=True,
            cubes=[CubePrimitive(pose=_pose((lo + hi) / 2), size=Vector3(x=size[0], y=size[1], z=size[2]),
                                 color=_colour((0.3, 0.6, 1.0), 0.08))]))
    return SceneUpdate(entities=entities)


def arm_transforms(stamp_ns: int, links: Sequence[tuple[str, Sequence[float], Sequence[float]]]
                   ) -> FrameTransforms:
    """Link poses `(name, xyz [m], quaternion xyzw)` in the world as FrameTransforms."""
    t = stamp(stamp_ns)
    return FrameTransforms(transforms=[
        FrameTransform(timestamp=t, parent_frame_id="world", child_frame_id=name,
                       translation=Vector3(x=float(p[0]), y=float(p[1]), z=float(p[2])),
                       rotation=Quaternion(x=float(q[0]), y=float(q[1]), z=float(q[2]), w=float(q[3])))
        for name, p, q in links])
