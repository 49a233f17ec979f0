"""Random imperfections: a smooth Gaussian random field of the cone's strength factor.

A single weak zone tells the band where to start; a random field lets the specimen choose.
The field is a sum of random Fourier modes (Rahimi–Recht random features of the Gaussian
covariance C(r) = exp(−|r|²/(2 ℓ²))):

    g(x) = √(2/M) Σ_m cos(k_m · x + θ_m),   k_m ~ N(0, I/ℓ²),  θ_m ~ U(0, 2π),

of zero mean and, for M → ∞, unit variance.  The strength factor on the cone (α → s α in the
Nikolaevskii model, ϰ → s ϰ in the Hencky cone) is s(x) = 1 + a g(x), clipped to
[1 − 3a, 1 + 3a], with the relative amplitude a = ``mesh.strength_noise`` and the
correlation length ℓ = ``mesh.strength_noise_length`` (m).

g is a function of the position only, drawn from ``mesh.strength_noise_seed``: the same seed
gives the same field on every mesh and on every number of MPI ranks (a cell's value is g at
its midpoint), so a mesh refinement or a parallel run sees the same imperfection.
"""
from __future__ import annotations

import numpy as np

MODES = 256   # M: the correlation of one field differs from the Gaussian by about 1/√M


def gaussian_random_field(x: np.ndarray, length: float, seed: int, modes: int = MODES):
    """g(x) at the points x (n × gdim, m): zero mean, unit variance, correlation length
    ``length`` (m); deterministic in ``seed``."""
    rng = np.random.default_rng(seed)
    gdim = x.shape[1]
    k = rng.normal(0.0, 1.0 / length, size=(modes, 3))[:, :gdim]   # same draws for 2D and 3D
    theta = rng.uniform(0.0, 2.0 * np.pi, size=modes)
    return np.sqrt(2.0 / modes) * np.cos(x @ k.T + theta).sum(axis=1)


def strength_noise(x: np.ndarray, amplitude: float, length: float, seed: int) -> np.ndarray:
    """Strength factor s = 1 + a g(x) at the points x (n × gdim), clipped to 1 ± 3a."""
    s = 1.0 + amplitude * gaussian_random_field(x, length, seed)
    return np.clip(s, 1.0 - 3.0 * amplitude, 1.0 + 3.0 * amplitude)
