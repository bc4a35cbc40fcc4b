"""The collaborative assembly state machine: which component, when, how fast.

Inputs (bridge messages, validated): AssemblyStep from the top-view
recogniser (gesture, step index into ASSEMBLY_TASK, confidence, progress)
and HandStates (world frame) for presence. Output: `decide(now)` says which
fetch to start, if any; the robot side runs it (`robot.cell_robot`).

Policies:
- reactive: a component is fetched when the operator asks for it, that is
  when the step that takes it becomes the expected one (the step before it
  was recognised done);
- anticipative: the operator's next steps are timed from the recognised step,
  the progress of the gesture under way and the durations this operator took
  so far (learned online, so a slow or fast operator is followed); each of the
  next takes must be in its slot `margin_s` before the operator reaches for
  it, and since one arm fetches one part at a time the latest start times are
  scheduled backward from the last take (a just-in-time plan, `start="latest"`).
  By default (`start="asap"`) a fetch starts as soon as the arm is free: the
  timing then only orders the fetches. A fetch needs its slot free; or, when the slot
  still holds the part of the take before, picked ahead: the arm lifts the
  part at the feeder and holds it there until the operator has taken the
  other (`robot.cell_robot`), when that order leaves the parts less late
  than fetching the other claw's part first.

Unusual events, each with its reaction (all logged, counted, published):
- low_confidence: a step below `min_confidence` is not acted on (the plan stays);
- out_of_order / repeated: logged; the plan keeps to the task (no extra part);
- no_take (a take gesture after which no part left its tray: a reach, a feint; the
  recogniser tells it from the trays' sensors): logged; the plan keeps to the task;
- skipped: the plan follows the recogniser to the new step; a part placed for
  a skipped take stays in its slot and serves the next one;
- operator_away (no hand seen for `away_s`): no new fetch; one under way ends
  at the wait pose; resume when the operator is back;
- operator_paused (no step change for `pause_s`): the timing model stops
  predicting (only the next take is prepared);
- grip_lost (a dropped part): the fetch is started again from the feeder;
- hand_in_path: handled by speed and separation monitoring (slow, stop), and
  kept from happening where the task says where the hands go: a tray the
  operator's hands pass or reach into is closed to the arm (`slot_open`)
  while that gesture is under way or about to start;
- lost_place (the operator waits, every tray empty, and the recogniser's step
  is more than two takes off): the next take's part is fetched anyway.
"""

from __future__ import annotations

from collections import defaultdict
from collections.abc import Callable

from bridge.messages import ASSEMBLY_TASK, AssemblyStep, CellState, HandState
from robot.assembly.config import TAKES, CellConfig, CellEvent, CellLog, CellTransition, Job
from robot.assembly.planning import first_fetch


class AssemblyCell:
    """The state machine; `on_step`/`on_hand` feed it, `decide` asks it what to do."""

    def __init__(self, config: CellConfig | None = None, task: tuple[str, ...] = ASSEMBLY_TASK):
        self.config = config or CellConfig()
        self.task = task
        self.log = CellLog()
        self.publish: Callable[[CellState], None] | None = None  # every transition and event
        # the trays' presence sensors, if the cell has them: slot -> a part lies on it. A
        # part gone from its tray was taken, even when the recogniser missed the take
        self.tray_sensor: Callable[[str], bool] | None = None
        self._seq = 0
        self.state = "idle"  # idle | fetching | paused
        self.step, self.cycle, self.active, self.progress = 0, 0, False, 0.0
        self._step_since = 0.0
        self._last_hand = None
        self.placed: dict[str, Job | None] = {"right": None, "left": None}  # slot -> part's job
        self.done_jobs: set[tuple[int, int]] = set()  # (cycle, step) already fetched or placed
        self.job: Job | None = None
        self._durations: dict[str, list[float]] = defaultdict(list)
        self._fetch_durations: list[float] = []
        self._now = 0.0
        self.away = False
        self._paused = False
        self._placed_at: dict[int, float] = {}  # take step -> when its part was placed
        self._taken_at: dict[str, float] = {}  # slot -> when its tray sensor saw a part go
        self._sweep_since: dict[str, tuple[float, str]] = {}  # slot -> (since, phase) closed

    # -- inputs ----------------------------------------------------------------------------
    def on_step(self, msg: AssemblyStep, now_s: float) -> None:
        """A recognised AssemblyStep (`msg.event`: the recogniser's verdict, if any)."""
        cfg = self.config
        self._now = now_s
        event = msg.event
        if (msg.confidence < cfg.min_confidence and msg.gesture != "none") or event == "uncertain":
            self._event("low_confidence", f"{msg.gesture} at {msg.confidence:.2f}: not acted on")
            return
        if event in ("out_of_order", "repeated"):
            self._event(event, f"{msg.gesture} logged, plan kept to step {self.step}")
        elif event == "no_take":
            self._event(event, f"{msg.gesture} took no part from its tray: plan kept to "
                               f"step {self.step}")
        # the recogniser only moves on through the task: a smaller index is the next cycle
        new_cycle = self.cycle + (1 if msg.step_index < self.step else 0)
        if (msg.step_index, new_cycle) != (self.step, self.cycle):
            prev_gesture = self.task[self.step]
            if event == "skipped" or (msg.step_index - self.step) % len(self.task) > 1:
                self._event("skipped", f"plan moved from step {self.step} to {msg.step_index}")
            else:
                # a take's time starts when its part was there: waiting is not working
                began = max(self._step_since, self._placed_at.get(self.step, 0.0))
                self._durations[prev_gesture].append(now_s - began)
            self._complete_takes(self.step, self.cycle, msg.step_index, new_cycle)
            self.step, self.cycle, self._step_since = msg.step_index, new_cycle, now_s
        self.active, self.progress = msg.gesture == self.task[self.step], msg.progress
        self._track_sweeps()

    def _complete_takes(self, step: int, cycle: int, new_step: int, new_cycle: int) -> None:
        """Steps from (cycle, step) up to (new_cycle, new_step) are over: their parts were taken."""
        n = len(self.task)
        k, c = step, cycle
        while (c, k) < (new_cycle, new_step):
            if k in TAKES:
                slot = TAKES[k][1]
                if self.placed[slot] is not None and self.placed[slot].step == k:
                    self.placed[slot] = None  # the operator took it
                self._taken_at.pop(slot, None)  # the take is done: the hand is back
            k += 1
            if k == n:
                k, c = 0, c + 1

    def on_hand(self, msg: HandState, now_s: float) -> None:
        """A HandState: presence of the operator."""
        if msg.detected:
            self._last_hand = now_s
        self._now = now_s

    # -- the plan --------------------------------------------------------------------------
    def step_duration(self, gesture: str) -> float:
        """How long this operator takes for a step of `gesture` (rest + gesture) [s]: the
        shortest of the last three, since a part late costs the operator, early costs nothing.
        """
        d = self._durations.get(gesture)
        if d:
            return float(min(d[-3:]))
        others = [x for v in self._durations.values() for x in v[-3:]]
        return float(min(others)) if others else self.config.step_s

    @property
    def fetch_duration(self) -> float:
        """Mean duration of the last three fetches [s] (the configured one before any)."""
        f = self._fetch_durations[-3:]
        return float(sum(f) / len(f)) if f else self.config.fetch_s

    def upcoming_takes(self, horizon: int | None = None,
                       steps: list | None = None) -> list[tuple[int, int, float]]:
        """The next takes (`horizon` of them, default the config's): (cycle, step, seconds
        until the operator reaches for it). `steps`: upcoming_steps(horizon), if at hand.
        """
        horizon = horizon or self.config.horizon
        steps = self.upcoming_steps(horizon) if steps is None else steps
        return [(c, k, t) for c, k, t in steps if k in TAKES][:horizon]

    def upcoming_steps(self, takes: int) -> list[tuple[int, int, float]]:
        """The steps from the one under way (or next) on, until `takes` takes are among them
        and one step beyond: (cycle, step, seconds until it starts; 0 for the current one).
        """
        n = len(self.task)
        out = []
        t = 0.0
        k, c = self.step, self.cycle
        # the step under way: what is left of it
        d = self.step_duration(self.task[k])
        elapsed = self._now - self._step_since
        first, seen = True, 0
        while seen <= takes:
            out.append((c, k, t))
            seen += k in TAKES
            if first:
                # an overrun step is taken to end now (a slower operator: the durations adapt)
                t += max(d - elapsed, 0.0) if not self.active else d * (1.0 - self.progress)
                first = False
            else:
                t += self.step_duration(self.task[k])
            k += 1
            if k == n:
                k, c = 0, c + 1
        return out

    def decide(self, now_s: float, robot_busy: bool) -> Job | None:
        """The fetch to start now, if any (None while the robot is busy)."""
        cfg = self.config
        self._now = now_s
        on_tray = {slot: self.tray_sensor(slot) for slot in self.placed} \
            if self.tray_sensor is not None else None
        if on_tray is not None:
            for slot, placed in self.placed.items():
                if placed is not None and not on_tray[slot]:
                    self.placed[slot] = None  # taken (usually before its step is recognised)
                    self._taken_at[slot] = now_s
                    self.log.counts["taken_by_tray_sensor"] += 1
        away = self._last_hand is None or now_s - self._last_hand > cfg.away_s
        if away != self.away:
            self.away = away
            if away:
                self._event("operator_away", "no new fetch until the operator is back")
            self._set_state("paused" if away else ("fetching" if robot_busy else "idle"),
                            "operator away" if away else "operator back")
        idle_s = now_s - self._step_since
        paused = idle_s > cfg.pause_s and not self._waiting_for_part()
        if paused and not self._paused:
            self._event("operator_paused", "only the next take is prepared")
        self._paused = paused
        if robot_busy or away:
            return None
        steps = self.upcoming_steps(cfg.horizon)
        upcoming = self.upcoming_takes(steps=steps)
        takes = [(c, k, t) for c, k, t in upcoming if (c, k) not in self.done_jobs]
        trays_empty = on_tray is not None and not any(on_tray.values())
        if not takes and trays_empty and idle_s > cfg.wait_s and not self.active:
            # the recogniser thinks every part the operator needs was delivered, yet the
            # trays are empty and the operator waits: look further ahead (lost_place below)
            takes = [(c, k, t) for c, k, t in self.upcoming_takes(2 * cfg.horizon)
                     if (c, k) not in self.done_jobs]
        if paused:
            takes = takes[:1]
        if not takes:
            self._set_state("idle", "nothing to fetch")
            return None
        n = len(self.task)
        waiting = idle_s > cfg.wait_s and not self.active
        if waiting:
            # the operator stands still: whatever the policy, and even if the recogniser is
            # a step or two off, fetch the first of the next two takes whose slot is empty
            pos = self.cycle * n + self.step
            near = [(c, k, t) for c, k, t in takes if (c * n + k) - pos <= 2
                    and self.placed[TAKES[k][1]] is None]
            if not near and trays_empty:
                # every tray empty and the operator waiting: it can only be waiting for a
                # part, however far the recogniser has lost its place in the task
                near = [(c, k, t) for c, k, t in takes if self.placed[TAKES[k][1]] is None][:1]
                if near:
                    self._event("lost_place", f"trays empty, operator waiting: fetching "
                                              f"step {near[0][1]} of cycle {near[0][0]}")
            if near:
                c, k, _ = near[0]
                comp, slot = TAKES[k]
                go = True
            else:
                waiting = False
        if not waiting:
            free = [(c, k, t) for c, k, t in takes if self.placed[TAKES[k][1]] is None]
            if cfg.policy == "anticipative" and takes:
                free = [first_fetch(self, takes, free, upcoming, steps)]
            if not free:
                return None  # every slot still holds the part of an earlier take
            c, k, _ = free[0]
            comp, slot = TAKES[k]
            if cfg.policy == "reactive":
                go = (c, k) == (self.cycle, self.step)
            elif (c, k) != takes[0][:2]:
                # the next take's slot is still in use: rather than stand idle, prepare the
                # first later take whose slot is free (the other claw's part)
                go = True
            elif cfg.start == "asap":
                go = True
            else:
                # latest start times, backward from the last take planned
                F = self.fetch_duration
                latest = None
                for _cc, _kk, tt in reversed(takes):
                    s_ = tt - F - cfg.margin_s
                    latest = s_ if latest is None else min(s_, latest - F)
                go = latest <= 0.0
        if not go:
            return None
        job = Job(comp, slot, k, c)
        self.job = job
        self.done_jobs.add((c, k))
        self._set_state("fetching", f"{comp} for step {k} of cycle {c} ({cfg.policy})")
        return job

    def slot_open(self, slot: str) -> bool:
        """May the arm go down to `slot` now? Not while the operator's hands are, or are about
        to be, there: a take's hand drawing back from the tray (until the take is recognised
        done, at most `retract_s` after the part went), and a gesture that sweeps past the
        tray (from the step before it while that is under way, to the gesture's end, at most
        `sweep_max_s` for each of the two).
        """
        cfg, now = self.config, self._now
        taken = self._taken_at.get(slot)
        if taken is not None and now - taken < cfg.retract_s:
            return False
        since = self._sweep_since.get(slot)
        return since is None or now - since[0] >= cfg.sweep_max_s

    def _track_sweeps(self) -> None:
        """Since when each swept tray is closed, per phase ("before": the step before the
        sweeping gesture under way; "during": the sweeping gesture expected or under way).
        """
        cfg, n, k = self.config, len(self.task), self.step
        for slot in {s for slots in cfg.sweeps.values() for s in slots}:
            phase = "during" if slot in cfg.sweeps.get(self.task[k], ()) else \
                ("before" if self.active and slot in cfg.sweeps.get(self.task[(k + 1) % n], ())
                 else None)
            since = self._sweep_since.get(slot)
            if phase is None:
                self._sweep_since.pop(slot, None)
                continue
            if since is None:
                self.log.counts["sweep_closed"] += 1
            if since is None or since[1] != phase:  # each phase has its own time limit
                self._sweep_since[slot] = (self._now, phase)

    def _waiting_for_part(self) -> bool:
        k = self.step
        return k in TAKES and self.placed[TAKES[k][1]] is None

    # -- outcomes from the robot -------------------------------------------------------------
    def stage(self, job: Job, now_s: float) -> None:
        """A part already in its slot when the cell starts (a shift starts with loaded trays)."""
        self.placed[job.slot] = job
        self._placed_at[job.step] = now_s
        self.done_jobs.add((job.cycle, job.step))

    def job_done(self, job: Job, now_s: float, duration_s: float) -> None:
        """A fetch put its part in its slot after `duration_s` of fetching."""
        self.placed[job.slot] = job
        self._placed_at[job.step] = now_s
        self._fetch_durations.append(duration_s)
        self.job = None
        self._set_state("idle", f"{job.component} in the {job.slot} slot")
        self._now = now_s

    def job_failed(self, job: Job, now_s: float, why: str) -> None:
        """The part was lost (grip_lost): fetch it again."""
        self.done_jobs.discard((job.cycle, job.step))
        self.job = None
        self._event(why, f"{job.component} fetched again from the feeder")
        self._set_state("idle", why)

    # -- log -------------------------------------------------------------------------------
    def _event(self, name: str, reaction: str) -> None:
        self.log.events.append(CellEvent(self._now, name, reaction))
        self.log.counts[name] += 1
        self._emit(self.state, name, True, reaction)

    def _set_state(self, new: str, why: str) -> None:
        if new != self.state:
            self.log.transitions.append(CellTransition(self._now, self.state, new, why))
            previous, self.state = self.state, new
            self._emit(previous, why, False, "")

    def _emit(self, previous: str, why: str, event: bool, reaction: str) -> None:
        if self.publish is None:
            return
        self._seq += 1
        job = f"{self.job.component}->{self.job.slot}" if self.job is not None else ""
        self.publish(CellState(max(0, round(self._now * 1e9)), self._seq, self.state, previous,
                               why, self.config.policy, min(self.step, len(self.task) - 1),
                               self.cycle, event, reaction, job))
