"""A ToF noise model: range noise growing with distance squared, flying pixels, dropouts.

- Gaussian depth noise with sigma = `sigma_1m` * (z / 1 m)^2 (about 5 mm at 1 m
  for a pico flexx-class camera).
- Flying pixels: on depth edges (a neighbour more than `edge_m` away), a
  fraction of pixels takes a depth between the two surfaces, as a ToF pixel
  that integrates both does.
- Dropouts: a fraction of random pixels, and pixels of low amplitude
  (grazing angles), read 0.
- The amplitude image: relative noise tied to the depth noise (the phase noise
  that makes the range noise is the amplitude's relative noise), zero where the
  depth has no reading (`apply_amplitude_noise`).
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
    # c / (4 pi f_mod) at 20 MHz modulation [m]: a ToF camera's depth noise sigma_d is its
    # phase noise times this, and the phase noise is the amplitude's relative noise, so
    # the amplitude image gets relative noise sigma_d / amplitude_scale_m (0.4 % at 1 m
    # for 5 mm of depth noise)
    amplitude_scale_m: float = 1.19

    @classmethod
    def clean(cls) -> TofNoise:
        """No noise at all (ground-truth depth)."""
        return cls(0.0, 0.0, 0.08, 0.0, 0.0)

    @classmethod
    def at_mm(cls, noise_mm: float) -> TofNoise:
        """The default noise with `noise_mm` of depth noise at 1 m; 0 mm: `clean()` (no
        flying pixels or dropouts either), as the evaluations' "0 mm" runs mean it.
        """
        return cls(sigma_1m=noise_mm / 1000.0) if noise_mm else cls.clean()


def apply_amplitude_noise(amplitude: np.ndarray, clean_depth: np.ndarray, noisy_depth: np.ndarray,
                          noise: TofNoise, rng: np.random.Generator) -> np.ndarray:
    """A noisy amplitude image to go with `apply_noise`'s depth: relative Gaussian noise
    of sigma_d(z) / `amplitude_scale_m`, and no return where the depth has none.
    """
    a = amplitude.astype(np.float32).copy()
    valid = clean_depth > 0
    if noise.sigma_1m > 0:
        z = clean_depth[valid]
        rel = noise.sigma_1m * z * z / noise.amplitude_scale_m
        a[valid] *= (1.0 + rel * rng.standard_normal(len(z))).astype(np.float32)
    a[noisy_depth <= 0] = 0
    return np.maximum(a, 0)


def apply_noise(depth: np.ndarray, cos_i: np.ndarray, noise: TofNoise,
                rng: np.random.Generator) -> np.ndarray:
    """A noisy copy of a clean depth image (0 = no reading stays 0)."""
    d = depth.astype(np.float32).copy()
    valid = d > 0
    if noise.sigma_1m > 0:
        d[valid] += (noise.sigma_1m * d[valid] ** 2 * rng.standard_normal(np.count_nonzero(valid))
                     ).astype(np.float32)
    if noise.flying_fraction > 0:
        big = np.where(valid, depth, 50.0)  # background (no return) counts as far
        edge = np.zeros_like(valid)
        other = np.zeros_like(d)
        for axis, shift in ((0, 1), (0, -1), (1, 1), (1, -1)):
            nb = np.roll(big, shift, axis=axis)
            jump = (nb - big) > noise.edge_m  # this pixel is the near side of an edge
            edge |= jump & valid
            other = np.where(jump & valid, np.minimum(nb, big + 1.0), other)
        fly = edge & (rng.random(d.shape) < noise.flying_fraction)
        mix = rng.random(np.count_nonzero(fly)).astype(np.float32)
        d[fly] = d[fly] + mix * (other[fly] - d[fly])
    if noise.dropout > 0:
        d[rng.random(d.shape) < noise.dropout] = 0
    if noise.min_cos_incidence > 0:
        d[valid & (cos_i < noise.min_cos_incidence)] = 0
    d[d < 0] = 0
    return d
