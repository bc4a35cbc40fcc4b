"""The One Euro filter (Casiez, Roussel, Vogel, CHI 2012) for noisy hand positions.

A low-pass whose cutoff rises with speed: still hands are smoothed hard (ToF
depth noise of ~1 cm on a hand centroid), fast ones follow with little lag.
"""

from __future__ import annotations

import math

import numpy as np


class OneEuro:
    """Vector One Euro filter; `min_cutoff` [Hz], `beta` [Hz per m/s], `d_cutoff` [Hz]."""

    def __init__(self, min_cutoff: float = 1.5, beta: float = 8.0, d_cutoff: float = 1.0):
        self.min_cutoff, self.beta, self.d_cutoff = min_cutoff, beta, d_cutoff
        self.reset()

    def reset(self) -> None:
        """Forget the past (the next sample passes unchanged)."""
        self._x: np.ndarray | None = None
        self._dx: np.ndarray | None = None
        self._t_ns: int | None = None

    @staticmethod
    def _alpha(cutoff: float, dt: float) -> float:
        tau = 1.0 / (2 * math.pi * cutoff)
        return 1.0 / (1.0 + tau / dt)

    def __call__(self, x, t_ns: int) -> np.ndarray:
        """Filter sample `x` taken at `t_ns`."""
        x = np.asarray(x, dtype=float)
        if self._x is None or self._t_ns is None or t_ns <= self._t_ns:
            self._x, self._dx, self._t_ns = x.copy(), np.zeros_like(x), t_ns
            return x.copy()
        dt = (t_ns - self._t_ns) / 1e9
        dx = (x - self._x) / dt
        a_d = self._alpha(self.d_cutoff, dt)
        self._dx = a_d * dx + (1 - a_d) * self._dx
        cutoff = self.min_cutoff + self.beta * float(np.linalg.norm(self._dx))
        a = self._alpha(cutoff, dt)
        self._x = a * x + (1 - a) * self._x
        self._t_ns = t_ns
        return self._x.copy()
