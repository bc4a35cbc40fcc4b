"""The assembly cell's settings, its takes (which step takes which part) and its log."""

from __future__ import annotations

from collections import defaultdict
from dataclasses import dataclass, field
from typing import NamedTuple

TAKES = {0: ("c1", "right"), 1: ("c2", "left"), 4: ("c3", "right")}  # step -> (component, slot)


@dataclass
class CellConfig:
    """Settings of the state machine."""

    policy: str = "anticipative"  # or "reactive"
    min_confidence: float = 0.5
    margin_s: float = 3.0  # a part should wait this long in its slot before it is needed
    wait_s: float = 2.0  # the operator idle this long with the next take's slot empty: fetch it
    fetch_s: float = 7.0  # first guess of a fetch's duration [s], then measured
    step_s: float = 2.5  # first guess of a step (rest + gesture) [s], then measured per gesture
    away_s: float = 1.5  # no hand seen this long: the operator has left
    pause_s: float = 6.0  # no step change this long (and not waiting for a part): a pause
    # takes planned ahead, from the one under way: 4, so that while the two slots hold the
    # parts of the next two takes, the two after them (one per slot) are both in the plan
    horizon: int = 4
    # anticipative: when a fetch starts. "asap": as soon as the arm is free and a planned
    # take's slot is free (or it can be picked ahead); "latest": at its latest start time,
    # just in time. Measured on the scenario: with one arm about as fast as the operator,
    # any error of the predicted step times makes a just-in-time part late, and the arm
    # cannot win back the time it stood idle; a part placed early costs nothing
    start: str = "asap"
    # trays a gesture's hands sweep past without taking from them (the box stands beyond the
    # left tray for the operator): closed to the arm from the step before it, while it is
    # under way, to the end of the gesture; at most `sweep_max_s` each (a recogniser that
    # never sees the end does not close a tray for good; a slow operator's screw takes 6 s)
    sweeps: dict = field(default_factory=lambda: {"G5": ("left",)})
    sweep_max_s: float = 8.0
    # a take's tray stays closed after its part was lifted, while the hand draws back
    # (until the take is recognised done, and at most this long) [s]
    retract_s: float = 1.5

    def __post_init__(self) -> None:
        if self.policy not in ("anticipative", "reactive"):
            raise ValueError(f"policy must be 'anticipative' or 'reactive', got {self.policy!r}")
        if self.start not in ("asap", "latest"):
            raise ValueError(f"start must be 'asap' or 'latest', got {self.start!r}")


@dataclass(frozen=True)
class Job:
    """One fetch: component into slot, for take `step` of task cycle `cycle`."""

    component: str
    slot: str
    step: int
    cycle: int


class CellTransition(NamedTuple):
    """A change of the cell's state."""

    t_s: float  # [s] when
    previous: str
    state: str
    why: str


class CellEvent(NamedTuple):
    """An unusual event and the cell's reaction to it."""

    t_s: float  # [s] when
    event: str
    reaction: str


@dataclass
class CellLog:
    """Every state change and event, with the time [s]."""

    transitions: list[CellTransition] = field(default_factory=list)
    events: list[CellEvent] = field(default_factory=list)
    counts: dict = field(default_factory=lambda: defaultdict(int))
