"""The assembly-anticipation scenario, in lockstep: operator, top-view perception, cell, robot.

Per control tick (1 kHz): the cell robot (speed and separation monitoring,
fetch path, IK + Ruckig, PyBullet). Per camera frame (15 Hz): the synthetic
operator's next pose (waiting for parts it needs), the top-view depth image
with the robot arm in it, the tracker and recogniser (`AssemblyPerception`),
and their HandStates and AssemblyStep, encoded and decoded by the bridge
codec as they would cross Zenoh (or, `transport="zenoh"`, published on a
Zenoh session and received by the cell's own through `robot.cell_link`), fed
to the state machine (`AssemblyCell`), which decides which fetch starts
when. Both policies see the same operators.
"""

from __future__ import annotations

import time
from contextlib import ExitStack
from dataclasses import dataclass, field

import numpy as np

from bridge.geometry import polyline_distance
from bridge.messages import ASSEMBLY_TASK, AssemblyStep, HandState, decode, encode
from bridge.transport import Node, TransportConfig, TransportError, free_tcp_port
from perception.assembly.node import AssemblyPerception
from perception.assembly.online import score_steps
from perception.synthetic.raycast import Capsule
from perception.training.assembly_data import HEADING, TopView
from robot.assembly import TAKES, AssemblyCell, CellConfig, Job
from robot.cell_link import CellLink
from robot.cell_robot import CellRobot
from robot.sim import SimConfig, SimWorld
from scenarios.assembly.operator import DEVIATIONS, AssemblyOperator

ARM_RADIUS_M = 0.065
HAND_RADIUS_M = 0.05
SLOT_CLEAR_M = 0.20  # [m] the operator takes a part when the TCP is this far from its tray
# [s] the run goes on this long after the operator's last gesture, at rest, so the recogniser
# sees that gesture end (the step-accuracy tolerance; `eval gestures` streams end alike)
TAIL_S = 1.5


@dataclass
class AssemblyConfig:
    """One run of the scenario."""

    cycles: int = 2
    policy: str = "anticipative"
    operators: tuple[int, ...] = (200, 201, 202, 203)  # one per cycle, in turn
    deviations: bool = True  # plan the unusual events over the cycles
    seed: int = 0
    max_cycle_s: float = 120.0  # a run stops (and says so) if a cycle takes longer
    # the trays hold the first cycle's first two parts when the operator starts (a shift
    # starts with the cell loaded); False: both start empty and the operator waits for them
    staged: bool = True
    # "depth": rendered top view -> tracker -> recogniser; "truth": the operator's own
    # time line as AssemblyStep and its true hands as HandStates (the robot side alone)
    perception: str = "depth"
    view: TopView = field(default_factory=TopView)
    # how the cell gets the frame's HandStates and AssemblyStep: "direct" (through the bridge
    # codec) or "zenoh" (published on a Zenoh session on loopback, received by the cell's
    # own session through `robot.cell_link`; still lockstep: each frame's messages are
    # waited for, so both give the same run)
    transport: str = "direct"

    def __post_init__(self) -> None:
        if self.cycles < 1:
            raise ValueError(f"cycles must be at least 1, got {self.cycles}")
        if self.policy not in ("anticipative", "reactive"):
            raise ValueError(f"policy must be 'anticipative' or 'reactive', got {self.policy!r}")
        if self.transport not in ("direct", "zenoh"):
            raise ValueError(f"transport must be 'direct' or 'zenoh', got {self.transport!r}")


def deviation_plan(cycles: int) -> dict[int, list[str]]:
    """Every deviation once, spread over the cycles (all in one when there is one cycle);
    from 3 cycles on the last one is kept clean, to measure the steady state.
    """
    plan: dict[int, list[str]] = {c: [] for c in range(cycles)}
    spread = cycles - 1 if cycles >= 3 else cycles
    for i, d in enumerate(DEVIATIONS):
        plan[i % spread].append(d)
    return plan


@dataclass
class RunResult:
    """Everything a run leaves for the metrics and the Gantt chart."""

    policy: str
    operator: object
    robot_phases: list[tuple[float, float, str]]  # t0, t1, phase
    cell_log: object
    step_log: list[tuple[float, int, str, str, float]]  # t, step, gesture, event, confidence
    min_hand_robot_m: float  # true hands against the arm's links (surface to surface)
    min_perceived_m: float
    slowdowns: int
    stops: int
    q: np.ndarray
    dq: np.ndarray
    ddq: np.ndarray
    drops: list[float]
    refetches: int
    duration_s: float
    wall_s: float
    frame_ms: list[float]
    timed_out: bool
    plan: dict = None  # cycle -> deviations planned in it
    min_true_at: tuple | None = None  # (t, side, robot phase) of the closest approach
    cell_states: list = field(default_factory=list)  # every CellState the cell published


def _truth_messages(operator: AssemblyOperator, pose, now_ns: int, seq: int):
    """HandStates of the operator's true hands (none while out of view), and the truths."""
    _, truths, _ = operator.operator.primitives(pose)
    away = operator.current is not None and operator.current.kind == "away"
    msgs = [HandState(now_ns, seq, s, not away, tuple(float(v) for v in truths[s].centre))
            for s in ("left", "right")]
    return msgs, truths


def _truth_step(operator: AssemblyOperator, now_ns: int, seq: int, last: tuple[int, str]):
    """AssemblyStep from what the operator really does: the step under way or next."""
    cur = operator.current
    n = len(ASSEMBLY_TASK)
    k = operator.step
    gesture = cur.kind if cur is not None and cur.kind in ASSEMBLY_TASK else "none"
    if cur is not None and cur.deviation:
        gesture = "none"  # deviations are not steps
    done = operator.run.step_ends
    # after a step's gesture ends the operator is on the next step
    if done and gesture == "none":
        c, kd, _t0, _t1 = done[-1]
        if (c, kd) >= (operator.cycle, k) or (c == operator.cycle - 1 and kd == n - 1):
            k = (kd + 1) % n
    event = "step_done" if (k != last[0] and last[1] != "none") else ""
    progress = operator.progress if gesture != "none" else 0.0
    return AssemblyStep(now_ns, seq, gesture, k, 1.0, progress, event)


def _arm_capsules(points: np.ndarray) -> list[Capsule]:
    return [Capsule(points[i], points[i + 1], ARM_RADIUS_M, 0.5) for i in range(len(points) - 1)]


class _Direct:
    """The cell's inputs handed over in-process, through the bridge codec."""

    def __init__(self, cell: AssemblyCell, robot: CellRobot):
        self.cell, self.robot = cell, robot

    def send(self, hands: list[HandState], step: AssemblyStep, t: float) -> None:
        for sent in hands:
            msg = decode(encode(sent))
            self.cell.on_hand(msg, t)
            self.robot.on_hand(msg, msg.stamp_ns)
        self.cell.on_step(decode(encode(step)), t)


class _OverZenoh:
    """The cell's inputs over two Zenoh sessions on loopback (perception's and the cell's)."""

    def __init__(self, cell: AssemblyCell, robot: CellRobot, stack: ExitStack):
        self.sent = 0  # messages published, so each frame's can be waited for
        port = free_tcp_port()
        self.node = stack.enter_context(
            Node("assembly-perception", TransportConfig(listen=[f"tcp/127.0.0.1:{port}"])))
        sub = stack.enter_context(
            Node("assembly-cell", TransportConfig(connect=[f"tcp/127.0.0.1:{port}"])))
        self.link = CellLink(sub, cell, on_hand=lambda m: robot.on_hand(m, m.stamp_ns))
        for key in self.link.keys:
            if not self.node.wait_for_subscriber(key, 10.0):
                raise TransportError(f"the cell's subscriber on {key} did not appear in 10 s")

    def send(self, hands: list[HandState], step: AssemblyStep, t: float) -> None:
        for h in hands:
            self.node.publish(self.node.keys.hand(h.side), h)
        self.node.publish(self.node.keys.assembly, step)
        self.sent += len(hands) + 1
        self.link.pump(expect=self.sent)


def run(config: AssemblyConfig, clf, progress=None, publish=None) -> RunResult:
    """One policy over `config.cycles` cycles; `clf` is the assembly classifier.

    Every state change and unusual event of the cell becomes a CellState, encoded and
    decoded as on the wire, kept in the result and, with `publish(key, msg)` (e.g. a Zenoh
    node's), published on `gesturearm/<cell>/robot/cell`.
    """
    wall0 = time.perf_counter()
    view = config.view
    plan = deviation_plan(config.cycles) if config.deviations else {}
    ops = [config.operators[c % len(config.operators)] for c in range(config.cycles)]
    operator = AssemblyOperator(ops, config.cycles, plan, view, seed=config.seed)
    if config.perception not in ("depth", "truth"):
        raise ValueError(f"perception must be 'depth' or 'truth', got {config.perception!r}")
    rng = np.random.default_rng(config.seed)
    if config.perception == "depth":
        renderer = view.renderer()
        percep = AssemblyPerception(clf, HEADING, renderer.render_background(5, rng))
    last_truth = (0, "none")
    cell = AssemblyCell(CellConfig(policy=config.policy))
    cell_states: list = []

    def _publish_cell(msg) -> None:
        cell_states.append(decode(encode(msg)))
        if publish is not None:
            publish(msg)

    cell.publish = _publish_cell
    with ExitStack() as stack:
        world = stack.enter_context(SimWorld(SimConfig(parts=())))
        robot = CellRobot(world)
        inputs = _OverZenoh(cell, robot, stack) if config.transport == "zenoh" else \
            _Direct(cell, robot)
        # a tray the cell keeps closed counts as busy: the part waits above its feeder. (Waiting
        # just short of the tray, tried in 4c69990, put the arm over the table in the top
        # camera's view; on 8 cycles the recogniser then lost its place for a cycle: 53 of 63
        # steps, the operator waiting 9 s)
        robot.slot_free = lambda slot: cell.placed[slot] is None and cell.slot_open(slot)
        cell.tray_sensor = robot.part_in_slot
        if config.staged:
            for k in (0, 1):  # G1's and G2's parts
                comp, slot = TAKES[k]
                robot.stage(comp, slot)
                cell.stage(Job(comp, slot, k, 0), 0.0)
        dt = robot.cfg.dt_s
        frame_every = int(round(1.0 / (view.fps * dt)))
        drop_cycle = next((c for c, d in plan.items() if "drop" in d), None)
        drops: list[float] = []
        refetches = 0
        phases: list[tuple[float, float, str]] = []
        step_log = []
        frame_ms = []
        min_true, min_seen = np.inf, np.inf
        min_true_at = None
        k = 0
        timed_out = False
        last_cycle_t = 0.0
        end_t = None  # the operator's last gesture done + TAIL_S
        while end_t is None or k * dt < end_t:
            now_ns = k * round(dt * 1e9)
            t = k * dt
            if k % frame_every == 0:
                f0 = time.perf_counter()
                # the operator reaches for a part once it lies on its tray and the arm has
                # left it (nobody reaches under a robot that is still letting go)
                tcp = robot.target
                slots = {s: robot.part_in_slot(s) and np.linalg.norm(tcp[:2] - np.array(xyz[:2]))
                         > SLOT_CLEAR_M for s, xyz in robot.geo.slots.items()}
                pose = operator.next_pose(t, slots, robot.busy)
                if operator.take_now is not None:
                    robot.take(operator.take_now)
                if pose is None:  # out of the camera's view
                    pose = operator.style.pose(np.zeros(4), np.zeros(4))
                    pose.position = pose.position + np.array([3.0, 0.0, 0.0])
                arm_pts = robot.arm_points()
                if config.perception == "truth":
                    hands, truth = _truth_messages(operator, pose, now_ns, k)
                    step = _truth_step(operator, now_ns, k, last_truth)
                    last_truth = (step.step_index, step.gesture)
                else:
                    percep.on_robot(decode(encode(robot.state_message(now_ns, k, arm_pts))))
                    rf = renderer.render(operator.operator, pose, now_ns, rng,
                                         moving=_arm_capsules(arm_pts))
                    out = percep.process(rf.frame)
                    hands, step, truth = out.hands, out.step, rf.hands
                frame_ms.append((time.perf_counter() - f0) * 1e3)
                inputs.send(hands, step, t)
                if step.event:
                    step_log.append((t, step.step_index, step.gesture, step.event, step.confidence))
                # contact check on the true hands (not the perceived ones)
                for side in ("left", "right"):
                    c = truth[side].centre
                    d = polyline_distance(c, arm_pts)
                    if d - ARM_RADIUS_M - HAND_RADIUS_M < min_true:
                        min_true = d - ARM_RADIUS_M - HAND_RADIUS_M
                        min_true_at = (round(t, 2), side, robot.phase)
                if np.isfinite(robot.monitor.min_distance_m):
                    min_seen = min(min_seen, robot.monitor.min_distance_m)
                if operator.run.cycle_ends and operator.run.cycle_ends[-1] > last_cycle_t:
                    last_cycle_t = operator.run.cycle_ends[-1]
                if t - last_cycle_t > config.max_cycle_s:
                    timed_out = True
                    break
                if progress is not None:
                    progress(t)
            job = cell.decide(t, robot.busy)
            if job is not None:
                robot.start(job, t)
            if drop_cycle == operator.cycle and not drops and robot.phase == "carry" and \
                    robot.runner.t_seg > 0.3 and robot.part is not None and \
                    robot.runner.segments[robot.runner.index].start[2] > 0.1:
                world.move_body(robot.part, (0.30, 0.0, robot.geo.part_size / 2))  # it slips
                drops.append(t)
            phase = robot.phase
            if not phases or phases[-1][2] != phase:
                if phases:
                    phases[-1] = (phases[-1][0], t, phases[-1][2])
                phases.append((t, t, phase))
            outcome, done_job = robot.tick(now_ns)
            if outcome == "done":
                # the fetch's own duration: holding its part for a busy slot is not fetching
                cell.job_done(done_job, t, t - robot.job_started_s - robot.held_s)
            elif outcome == "grip_lost":
                cell.job_failed(done_job, t, "grip_lost")
                refetches += 1
            k += 1
            if end_t is None and operator.done:
                end_t = k * dt + TAIL_S
        if phases:
            phases[-1] = (phases[-1][0], k * dt, phases[-1][2])
        rec = robot.rec

        return RunResult(config.policy, operator, phases, cell.log, step_log, min_true, min_seen,
                         robot.slowdowns, robot.stops, np.array(rec.q), np.array(rec.dq),
                         np.array(rec.ddq), drops, refetches, k * dt,
                         time.perf_counter() - wall0, frame_ms, timed_out, plan, min_true_at,
                         cell_states)


def step_accuracy(res: RunResult, tol_s: float = 1.5) -> tuple[float, int, int]:
    """Fraction of the operator's task steps recognised as that step, done between its start
    and `tol_s` after its end (in order: each recognition counts once).
    """
    calls = [(t, g) for t, _s, g, e, _c in res.step_log if e in ("step_done", "skipped")]
    truth = [(ASSEMBLY_TASK[step], t0, t1) for _c, step, t0, t1 in res.operator.run.step_ends]
    ok, _ = score_steps(truth, calls, tol_s)
    return (ok / len(truth) if truth else 0.0), ok, len(truth)
