"""Feeding an assembly cell the messages the top-view perception would send."""

from __future__ import annotations

from bridge.messages import AssemblyStep, HandState


def hand(t):
    """A HandState of the operator's right hand seen at time t [s]."""
    return HandState(int(t * 1e9), 1, "right", True, (0.9, 0.3, 0.35))


def step(cell, t, k, gesture="none", conf=1.0, progress=0.0, event=""):
    """The operator seen, then the recogniser's AssemblyStep for step k, at time t [s]."""
    cell.on_hand(hand(t), t)
    cell.on_step(AssemblyStep(int(t * 1e9), 1, gesture, k, conf, progress, event), t)


def deliver(cell, job, t, fetch_s=7.0):
    """The robot put `job`'s part in its slot at t [s] after `fetch_s` of fetching."""
    cell.job_done(job, t, fetch_s)
