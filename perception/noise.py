"""A ToF noise model: range noise growing with distance squared, flying pixels, dropouts.

- Gaussian depth noise with sigma = `sigma_1m` * (z / 1 m)^2 (about 5 mm at 1 m
  for a pico flexx-class camera).
- Flying pixels: on depth edges (a neighbour more than `edge_m` away), a
  fraction of pixels takes a depth between the two surfaces, as a ToF pixel
  that integrates both does.
- Dropouts: a fraction of random pixels, and pixels of low amplitude
  (grazing angles), read 0.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class TofNoise:
    """Noise settings; `sigma_1m=0` and zero fractions give a clean frame."""

    sigma_1m: float = 0.005  # [m] depth noise at 1 m
    flying_fraction: float = 0.5  # of edge pixels
    edge_m: float = 0.08  # [m] depth jump that makes an edge
    dropout: float = 0.005  # random missing pixels
    min_cos_incidence: float = 0.12  # grazing pixels drop out

    @classmethod
    def clean(cls) -> TofNoise:
        return cls(0.0, 0.0, 0.08, 0.0, 0.0)


def apply_noise(depth: np.ndarray, cos_i: np.ndarray, noise: TofNoise,
                rng: np.random.Generator) -> np.ndarray:
    """A noisy copy of a clean depth image (0 = no reading stays 0). Float32; random
    numbers are drawn per pixel for the depth noise only."""
    clean = np.asarray(depth, dtype=np.float32)
    d = clean.copy()
    valid = clean > 0
    if noise.sigma_1m > 0:  # sigma grows with z^2; pixels with no reading (z = 0) stay 0
        d += np.float32(noise.sigma_1m) * clean * clean * rng.standard_normal(
            d.shape, dtype=np.float32)
    if noise.flying_fraction > 0:
        big = np.where(valid, clean, np.float32(50.0))  # background (no return) counts as far
        edge = np.zeros_like(valid)
        other = np.zeros_like(d)
        up, down, left, right = np.s_[1:, :], np.s_[:-1, :], np.s_[:, 1:], np.s_[:, :-1]
        for px, nb in ((up, down), (down, up), (left, right), (right, left)):  # 4 neighbours
            near_side = ((big[nb] - big[px]) > noise.edge_m) & valid[px]  # of an edge
            edge[px] |= near_side
            np.copyto(other[px], np.minimum(big[nb], big[px] + np.float32(1.0)), where=near_side)
        e = np.flatnonzero(edge)  # few: draw for these only
        fly = e[rng.random(len(e), dtype=np.float32) < noise.flying_fraction]
        df, of = d.ravel(), other.ravel()
        df[fly] += rng.random(len(fly), dtype=np.float32) * (of[fly] - df[fly])  # in between
    if noise.dropout > 0:  # as many as a per-pixel coin would drop, at random pixels
        lost = rng.integers(0, d.size, rng.binomial(d.size, noise.dropout))
        d.ravel()[lost] = 0
    if noise.min_cos_incidence > 0:
        d[valid & (cos_i < noise.min_cos_incidence)] = 0
    np.maximum(d, 0, out=d)
    return d
