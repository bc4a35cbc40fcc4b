"""`gesturearm teleop` in lockstep: depth frame -> perception -> HandState (encoded and
validated by the controller's Inbox, as over Zenoh) -> controller node -> PyBullet, on one
simulated clock (a frame every 1/30 s, a control tick every 1 ms); deterministic and as fast
as the CPU allows. `--realtime` is `scenarios.teleop.realtime`.
"""

from __future__ import annotations

import json
import sys
from pathlib import Path

import numpy as np

from bridge.geometry import ray_plane
from bridge.messages import encode
from perception.gestures.arm_gestures import ArmGestures
from perception.pipeline import Perception
from perception.synthetic.noise import TofNoise
from perception.synthetic.scene import Camera, SceneConfig, SceneRenderer
from perception.synthetic.scripts import OPERATOR_X, default_operator
from robot.node import AliveChange, ControllerNode
from robot.sim import SimWorld
from scenarios.cellview import open_controller_views
from scenarios.teleop import script
from scenarios.teleop.config import TeleopRunConfig, controller_node_config
from scenarios.teleop.metrics import teleop_metrics
from scenarios.teleop.report import report_md, write_plots


def run_lockstep(cfg: TeleopRunConfig, out_dir: Path, video: bool = False,
                 posture=None, five_state=None, mcap: bool = False, mcap_depth: bool = False,
                 foxglove_port: int | None = None) -> dict:
    """One lockstep session; writes metrics.json, report.md and PNGs into out_dir.

    `mcap`: also teleop.mcap (the messages and their Foxglove views, on the simulated
    clock; `mcap_depth` adds the depth frames); `foxglove_port`: a live Foxglove server.
    """
    from perception.training.defaults import (
        default_candidate_model,
        default_centre_model,
        default_five_state_model,
        default_posture_model,
    )

    out_dir.mkdir(parents=True, exist_ok=True)
    posture = posture or default_posture_model()
    five_state = five_state or default_five_state_model()
    centre = default_centre_model()
    ranker = default_candidate_model()
    camera = Camera.front(cfg.resolution, operator_x=OPERATOR_X)
    noise = TofNoise.at_mm(cfg.noise_mm)
    renderer = SceneRenderer(camera, SceneConfig(noise=noise))
    op = default_operator()
    rng = np.random.default_rng(cfg.seed)
    per = Perception(posture, centre=centre, ranker=ranker)
    gestures = ArmGestures(five_state)
    world = SimWorld()
    node = ControllerNode(controller_node_config(cfg), world=world, connect=False)
    view, sinks = open_controller_views(node, str(out_dir / "teleop.mcap") if mcap else None,
                                        foxglove_port, mcap_depth, wired=False)
    key = {s: node.keys.hand(s) for s in ("left", "right")}
    gkey = {s: node.keys.gesture(s) for s in ("left", "right")}
    frames_log, tcp_log = [], []
    writer = None
    n_frames = int(cfg.duration_s * cfg.fps)
    dt_ns = node.dt_ns
    t_ns = 0
    down = False
    try:
        for k in range(n_frames):
            t_frame = round(k * 1e9 / cfg.fps)
            while t_ns < t_frame:  # control ticks up to this frame's capture time
                node.advance(t_ns)
                tcp_log.append((t_ns, world.link_pose("tcp")[0]))
                t_ns += dt_ns
            t = t_frame / 1e9
            m = script.moment(t, op, camera)
            if m.phase == "perception_down":
                if not down:
                    node.deliver(AliveChange(False), t_frame)
                    down = True
                continue
            if down:  # perception restarts: a new node, seq from 1 again
                down = False
                per = Perception(posture, centre=centre, ranker=ranker)
                gestures = ArmGestures(five_state)
                node.deliver(AliveChange(True), t_frame)
            rf = renderer.render(op, m.pose, t_frame, rng)
            res = per.process(rf.frame)
            view.on_frame(rf.frame, res, t_frame)
            for msg in per.to_hand_states(res):
                payload = encode(msg)
                view.on_message(key[msg.side], msg, t_frame, payload)
                got = node.hand_inbox.offer(key[msg.side], payload)
                if got is not None:
                    node.deliver(got, t_frame)
            g = gestures.update(rf.frame, res.head_world,
                                {s: h.p_world if h.detected else None for s, h in res.hands.items()})
            for msg in gestures.messages(g, rf.frame.stamp_ns):
                payload = encode(msg)
                view.on_message(gkey[msg.side], msg, t_frame, payload)
                got = node.gesture_inbox.offer(gkey[msg.side], payload)
                if got is not None:
                    node.deliver(got, t_frame)
            right = res.hands["right"]
            truth = rf.hands["right"]
            spot = ray_plane(truth.centre, (truth.centre - truth.shoulder)
                             / np.linalg.norm(truth.centre - truth.shoulder), 0.0)
            frames_log.append({
                "t": t, "phase": m.phase, "posture_true": m.posture,
                "hand_true": rf.hands["right"].centre.tolist(), "in_view": bool(rf.in_view("right")),
                "detected": bool(right.detected), "hand_est": right.p_world.tolist(),
                "posture_est": right.posture, "engaged": node.policy.engaged,
                "gesture_est": g["right"].state, "gesture_raw": g["right"].raw_state,
                "spot_true": spot.tolist() if spot is not None and m.phase == "pointing" else None,
                "perception_ms": res.stage_ms["total"]})
            if video:
                writer = _video_frame(writer, out_dir / "teleop.mp4", rf.frame, res, world, cfg.fps,
                                      f"right arm: {g['right'].state}"
                                      + (" (ray)" if g["right"].ray is not None else "")
                                      + f" | {node.policy.reason}")
        for _ in range(500):  # half a second more to come to rest
            node.advance(t_ns)
            tcp_log.append((t_ns, world.link_pose("tcp")[0]))
            t_ns += dt_ns
    finally:
        if writer is not None:
            writer.release()
        for sink in sinks:
            sink.close()
        world.close()
    metrics = teleop_metrics(node, frames_log, tcp_log, cfg)
    ref, ref_t = metrics.pop("_ref"), metrics.pop("_t")
    (out_dir / "metrics.json").write_text(json.dumps(metrics, indent=2))
    write_plots(out_dir, node, frames_log, tcp_log, metrics, cfg, ref, ref_t)
    (out_dir / "report.md").write_text(report_md(metrics, cfg))
    return metrics


def _video_frame(writer, path: Path, frame, res, world, fps, caption: str = ""):
    import cv2

    from perception.draw import draw_result

    left = draw_result(frame, res, 2)
    if caption:
        cv2.putText(left, caption, (6, left.shape[0] - 8), cv2.FONT_HERSHEY_SIMPLEX, 0.45,
                    (255, 255, 255), 1, cv2.LINE_AA)
    h = left.shape[0]
    rgb = world.render(width=int(h * 4 / 3), height=h) if hasattr(world, "render") else None
    right = cv2.cvtColor(rgb, cv2.COLOR_RGB2BGR) if rgb is not None else np.zeros_like(left)
    img = np.hstack([left, right])
    if writer is None:
        from scenarios.video import H264Writer

        writer = H264Writer(path, fps)
    writer.write(img)
    return writer


# -- metrics --------------------------------------------------------------------------------
def main_lockstep(args) -> int:
    """`gesturearm teleop` in lockstep: run, write the report, return the exit code."""
    cfg = TeleopRunConfig.from_toml(Path(args.config)) if args.config else TeleopRunConfig()
    if args.duration:
        cfg.duration_s = float(args.duration)
    out = Path(args.out)
    m = run_lockstep(cfg, out, video=args.video, mcap=args.mcap, mcap_depth=args.mcap_depth,
                     foxglove_port=args.foxglove)
    print(json.dumps({k: m[k] for k in ("tracking_rms_mm", "lag_ms", "stop_time_ms",
                                        "limit_violations")}, indent=1))
    print(f"wrote {out}/metrics.json, report.md, teleop.png" + (", teleop.mp4" if args.video else "")
          + (", teleop.mcap" if args.mcap else ""), file=sys.stderr)
    bad = sum(m["limit_violations"].values())
    return 0 if bad == 0 else 1
