"""Link collisions, the guards: a velocity damper on the IK reference and a brake on the
commanded arm (see `robot.collision`).
"""

from __future__ import annotations

import numpy as np

from robot.braking import brake_path, stop_position
from robot.collision.model import CollisionConfig, CollisionModel


class ReferenceDamper:
    """The IK reference's velocity damper (Faverjon & Tournassoud 1987): the joint step of
    every tick is projected so no pair closer than `influence_m` closes faster than
    `rate_per_s` x (distance - stop_m); inside stop_m a pair opens at that rate. Pairs
    that open, and motion along an obstacle, are never limited. After a collision stop,
    `backoff` steps straight away from the pairs inside their stop distance.
    """

    FD_STEP_RAD = 1e-5
    MINOR_SHARE = 0.25  # of the back-off's largest joint component

    def __init__(self, model: CollisionModel, config: CollisionConfig, q: np.ndarray, dt_s: float):
        self.config, self.dt_s = config, dt_s
        self.probe = CollisionModel.Probe(model)
        self._fd = CollisionModel.Probe(model)  # the back-off's differences, apart
        self.stop, _ = model.margins(config)
        self.reset(q)

    def reset(self, q: np.ndarray) -> None:
        """The reference jumped (a new mode starts from the commanded state)."""
        self.probe.forget()
        self.accept(np.array(q, dtype=float))

    def constrain(self, q: np.ndarray, dq: np.ndarray) -> tuple[np.ndarray, int]:
        """The step `dq` [rad] from `q` (the configuration of the last call) within the
        damper; returns it and how many pairs bound it (0: unchanged).

        A pair that the step cannot close by more than its bound allows, even at its
        lever (`CollisionModel.lever`), needs no gradient; if the projection changes the
        step, every pair within influence_m is taken into account.
        """
        cfg = self.config
        active = np.flatnonzero(self.d < cfg.influence_m)
        if active.size == 0:
            return dq, 0
        rate = cfg.rate_per_s * self.dt_s
        # inside stop_m the bound turns positive: the pair is pushed back out (a bound of
        # 0 there lets a reference sliding along an obstacle sink in by curvature)
        bounds = -rate * (self.d[active] - self.stop[active])
        risky = self.probe.cm.lever[active] @ np.abs(dq) > -bounds
        if not risky.any():
            return dq, 0
        self.probe.jacobians()
        out, bound_by = self._project(active[risky], bounds[risky], dq)
        if bound_by and not risky.all():
            out, bound_by = self._project(active, bounds, dq)
        return out, bound_by

    def _project(self, pairs: np.ndarray, bounds: np.ndarray, dq: np.ndarray) -> tuple[np.ndarray, int]:
        """Alternating projections of `dq` onto the half-spaces grad . dq >= bound."""
        grads = [self.probe.gradient(int(k)) for k in pairs]
        bound_by = set()
        dq = dq.copy()
        for _ in range(4):
            moved = False
            for i, (g, b) in enumerate(zip(grads, bounds)):
                c = float(g @ dq)
                if c < b - 1e-12:
                    gg = float(g @ g)
                    if gg > 1e-12:
                        dq += g * ((b - c) / gg)
                        bound_by.add(i)
                        moved = True
            if not moved:
                break
        return dq, len(bound_by)

    def backoff(self, q: np.ndarray, step_rad: float) -> np.ndarray | None:
        """A step [rad] from `q` (the last call's configuration) straight away from every
        pair inside its stop distance, or None when every pair is out of it.

        The direction is the sum of the pairs' unit distance gradients by central
        differences (a box resting flat on the table has no useful witness-point
        gradient: its distance is the lowest of its corners, and turning it either way
        closes it, which the differences see as 0); each joint moves the way that opens
        them, the largest by `step_rad` (joints below MINOR_SHARE of it stay still), within
        the damper for the other pairs.
        """
        near = np.flatnonzero(self.d < self.stop)
        if near.size == 0:
            return None
        h = self.FD_STEP_RAD
        grads = np.empty((near.size, len(q)))
        for i in range(len(q)):
            e = np.zeros(len(q))
            e[i] = h
            grads[:, i] = (self._fd.some(q + e, near) - self._fd.some(q - e, near)) / (2 * h)
        norms = np.maximum(np.linalg.norm(grads, axis=1), 1e-12)
        u = (grads / norms[:, None]).sum(axis=0)
        big = float(np.abs(u).max())
        if big < 1e-12:
            return np.zeros(len(q))
        # joints that open the pairs little stay still: the jerk-limited follower starts
        # every moving joint alike, whatever its share of the step
        u[np.abs(u) < self.MINOR_SHARE * big] = 0.0
        dq, _ = self.constrain(q, u * (step_rad / big))
        return dq

    def accept(self, q_new: np.ndarray) -> None:
        """The reference moved to `q_new`: distances there (for the next step; exact for
        the pairs within influence_m, bounds for the others).
        """
        self.d = self.probe.bounded(q_new, self.config.influence_m)


class BrakeGuard:
    """The commanded arm's brake, as `JointTrajectory.update`'s guard: if braking from the
    tick's new state would take a pair inside its floor anywhere on the way to rest, the
    tick is redone braking from the state before, whose braking path was checked a tick
    earlier. The floor is `brake_m`; a pair that starts a motion near or inside it gets a
    floor of its own (`reset`), which it keeps until it is clear again.

    The braking path is `robot.braking`'s (each axis on its own, as Ruckig brakes the
    servo, equal to it to 1e-9 rad): its rest configuration is checked, and points on the
    way for the pairs within reach of their floor there (`CollisionModel.lever`: how far
    a joint change can move a pair's bodies together).
    """

    ALLOWANCE_M = 0.001
    MAX_SAMPLES = 16  # points on the braking path, the last at rest
    SAMPLE_STEP_RAD = 0.005  # a point on the way for each this much of the longest travel

    def __init__(self, model: CollisionModel, config: CollisionConfig, q: np.ndarray,
                 a_max: np.ndarray, j_max: np.ndarray):
        self.config = config
        self.probe = CollisionModel.Probe(model)
        self._rest = CollisionModel.Probe(model)  # follows the rest configuration
        self.stop, self.brake = model.margins(config)
        self.lever = model.lever
        self.a_max, self.j_max = np.asarray(a_max, float), np.asarray(j_max, float)
        # n points on the way (the last at rest), for n = 1 .. MAX_SAMPLES
        self._fractions = [np.linspace(1 / n, 1.0, n) for n in range(1, self.MAX_SAMPLES + 1)]
        self._paths = [np.empty((n, len(self.a_max))) for n in range(1, self.MAX_SAMPLES + 1)]
        self.floor = self.brake.copy()
        self.reset(q)

    def reset(self, q: np.ndarray) -> None:
        """The commanded arm starts a new motion from `q` (at rest or not)."""
        self._rest.forget()
        d = self.probe.distances(np.array(q, dtype=float))
        # a pair that comes near or inside its brake distance gets a floor of its own: its
        # distance less the allowance (at most half of the way to contact, no deeper if it
        # touches). Over brake-and-back-off cycles it keeps that floor (it never ratchets
        # down) and loses it once the pair is clear again.
        own = np.where(d > 0.0, np.maximum(d - self.ALLOWANCE_M, 0.5 * d), d)
        kept = np.minimum(self.floor, d)
        floor = np.where(self.floor >= self.brake, np.minimum(own, self.brake), kept)
        self.floor = np.where(d >= self.brake + self.ALLOWANCE_M, self.brake, floor)

    def safe(self, q: np.ndarray, dq: np.ndarray, ddq: np.ndarray) -> bool:
        """Whether braking may wait: braking from this commanded state [rad, rad/s,
        rad/s^2] keeps every pair outside its floor (at the rest configuration, and for
        the pairs within reach of their floor at one point on the way for each
        SAMPLE_STEP_RAD the farthest-travelling joint has to go, up to MAX_SAMPLES).
        """
        rest = stop_position(q, dq, ddq, self.a_max, self.j_max)
        travel = float(np.abs(rest - q).max())
        n = min(max(int(np.ceil(travel / self.SAMPLE_STEP_RAD)), 1), len(self._fractions))
        path = self._paths[n - 1]
        brake_path(q, dq, ddq, self.a_max, self.j_max, self._fractions[n - 1], path)
        reach = self.lever @ np.abs(path[-1] - q)
        d = self._rest.bounded(path[-1], self.floor + reach)  # exact where it matters
        if (d < self.floor).any():
            return False
        within = np.flatnonzero(d - reach < self.floor)
        if within.size == 0:
            return True
        floor = self.floor[within]
        # per point on the way, the pairs that the distance at rest does not vouch for there
        checks = d[within] - np.abs(path[:-1] - path[-1]) @ self.lever[within].T < floor
        for row, check in zip(path[:-1], checks):
            if not check.any():
                continue
            pairs = within[check]
            if pairs.size <= self.probe.FEW_PAIRS:
                dist = self.probe.some(row, pairs)
            else:
                dist = self.probe.distances(row)[pairs]
            if (dist < floor[check]).any():
                return False
        return True

    def path_clear(self, q_from: np.ndarray, q_to: np.ndarray, step_rad: float = 0.02) -> bool:
        """Whether the straight joint path keeps every pair out of `stop_m` (or no closer
        than it starts, for a pair that starts inside).
        """
        n = max(int(np.ceil(np.abs(q_to - q_from).max() / step_rad)), 1)
        d0 = self.probe.distances(q_from)
        floor = np.minimum(d0, self.stop)
        for s in np.linspace(0.0, 1.0, n + 1)[1:]:
            if (self.probe.distances(q_from + s * (q_to - q_from)) < floor - 1e-9).any():
                return False
        return True
