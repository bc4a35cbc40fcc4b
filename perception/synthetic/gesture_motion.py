"""Scripted arm gestures at the joint-angle level, with a state label per frame (30 Hz).

One sequence of one arm: idle -> preparation -> stroke (pointing or hello) ->
retraction -> idle, repeated. Operators differ in speed (+-40 %), amplitude,
where they point, how they wave, tremor and sensor noise; the other arm stays
idle (its frames are idle examples). Poses are the 4 angles of
`perception.synthetic.human.arm_dh` (q1 flexion, q2 abduction, q3 rotation, q4 elbow).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from bridge.messages import GESTURE_STATES

STATES = GESTURE_STATES
REST = np.array([0.05, 0.12, 0.0, 0.25])


@dataclass(frozen=True)
class GestureStyle:
    """How one operator gestures."""

    speed: float  # 0.6 .. 1.4
    amplitude: float  # 0.8 .. 1.2
    tremor_rad: float
    noise_rad: float
    wave_hz: float

    @classmethod
    def random(cls, rng: np.random.Generator, noise_deg: float = 3.0) -> GestureStyle:
        """A random operator style (anthropometry, speed, noise)."""
        return cls(float(rng.uniform(0.6, 1.4)), float(rng.uniform(0.8, 1.2)),
                   float(np.radians(rng.uniform(0.5, 2.0))), float(np.radians(noise_deg)),
                   float(rng.uniform(1.5, 3.0)))


def _min_jerk(s: np.ndarray) -> np.ndarray:
    s = np.clip(s, 0, 1)
    return 10 * s ** 3 - 15 * s ** 4 + 6 * s ** 5


def _segment(q0, q1, n):
    s = _min_jerk(np.linspace(0, 1, max(n, 2)))
    return q0[None, :] + s[:, None] * (q1 - q0)[None, :]


def gesture_sequence(rng: np.random.Generator, style: GestureStyle, n_gestures: int = 6,
                     fps: float = 30.0) -> tuple[np.ndarray, np.ndarray]:
    """(angles (n, 4), labels (n,) as indices into STATES) for one arm."""
    qs, ls = [], []

    def add(q, label):
        qs.append(q)
        ls.append(np.full(len(q), STATES.index(label)))

    def frames(seconds):
        return max(2, int(round(seconds / style.speed * fps)))

    rest = REST + rng.normal(0, 0.04, 4)
    for _ in range(n_gestures):
        n_idle = frames(rng.uniform(0.8, 2.5))
        t = np.arange(n_idle) / fps
        sway = 0.03 * np.sin(2 * np.pi * rng.uniform(0.2, 0.5) * t)[:, None] * np.array([1, 0.5, 0, 1])
        add(rest + sway, "idle")
        kind = "pointing" if rng.random() < 0.5 else "hello"
        a = style.amplitude
        if kind == "pointing":
            stroke_q = np.array([rng.uniform(0.9, 1.6) * a, rng.uniform(0.0, 0.8), rng.uniform(-0.3, 0.3),
                                 rng.uniform(0.0, 0.3)])
        else:
            stroke_q = np.array([rng.uniform(0.3, 0.9) * a, rng.uniform(0.8, 1.3), 0.0,
                                 rng.uniform(1.2, 1.8)])
        add(_segment(qs[-1][-1], stroke_q, frames(rng.uniform(0.5, 1.0))), "preparation")
        n_stroke = frames(rng.uniform(1.0, 2.5))
        t = np.arange(n_stroke) / fps
        if kind == "pointing":
            q = stroke_q + style.tremor_rad * rng.standard_normal((n_stroke, 4)) * 0.5
        else:
            amp = rng.uniform(0.35, 0.7) * a
            q = np.repeat(stroke_q[None], n_stroke, 0)
            q[:, 2] += amp * np.sin(2 * np.pi * style.wave_hz * style.speed * t)
        add(q, kind)
        add(_segment(qs[-1][-1], rest, frames(rng.uniform(0.5, 1.0))), "retraction")
    add(rest + np.zeros((frames(1.0), 4)), "idle")
    q = np.vstack(qs)
    q += style.noise_rad * rng.standard_normal(q.shape)
    return q, np.concatenate(ls)


def idle_sequence(rng: np.random.Generator, style: GestureStyle, n: int) -> np.ndarray:
    """The other arm: resting with sway and noise."""
    t = np.arange(n) / 30.0
    rest = REST + rng.normal(0, 0.04, 4)
    sway = 0.03 * np.sin(2 * np.pi * rng.uniform(0.2, 0.5) * t)[:, None] * np.array([1, 0.5, 0, 1])
    return rest + sway + style.noise_rad * rng.standard_normal((n, 4))


def steering_sequence(rng: np.random.Generator, style: GestureStyle, n: int) -> np.ndarray:
    """A hand-guiding arm: the hand raised in front of the chest, moving slowly and smoothly
    (the teleop clutch's motions). No gesture: labelled idle, the classifier's null class.
    """
    lo, hi = np.array([0.3, -0.1, -0.4, 0.7]), np.array([1.2, 0.6, 0.4, 1.7])
    keys = rng.uniform(lo, hi, (max(2, n // 45 + 2), 4))  # a new waypoint every ~1.5 s
    t_key = np.linspace(0, n - 1, len(keys))
    q = np.stack([np.interp(np.arange(n), t_key, keys[:, k]) for k in range(4)], 1)
    kernel = np.hanning(25)
    kernel /= kernel.sum()
    pad = np.pad(q, ((12, 12), (0, 0)), mode="edge")
    q = np.stack([np.convolve(pad[:, k], kernel, mode="valid") for k in range(4)], 1)
    return q + style.noise_rad * rng.standard_normal(q.shape)


def operator_sequences(operator: int, n_sequences: int = 3, noise_deg: float = 3.0):
    """[(angles, labels)] of one operator: gesturing arm sequences plus idle-arm ones."""
    rng = np.random.default_rng(70_000 + operator)
    style = GestureStyle.random(rng, noise_deg)
    out = []
    for _ in range(n_sequences):
        q, lab = gesture_sequence(rng, style)
        out.append((q, lab))
    q_idle = idle_sequence(rng, style, 300)
    out.append((q_idle, np.zeros(len(q_idle), int)))
    return out
