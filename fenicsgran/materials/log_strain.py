"""Hencky's logarithmic strain h = ln √b, b = F Fᵀ, of a general 3×3 F, and its derivative.

Seed "The theory of finite strains of a granular material", §2: with the eigenvalues
l1 ≤ l2 ≤ l3 of b and f(l) = ½ ln l, the Lagrange–Sylvester form (2.9) is the second-order
interpolation polynomial of f at the nodes l_i,

    h = f[l1] δ + f[l1; l2] (b − l1 δ) + f[l1; l2; l3] (b − l1 δ)(b − l2 δ)     (2.9)

(Hermite when nodes coincide).  The divided differences are evaluated in forms that are exact
and free of cancellation, so h is accurate at F = I and at any repeated eigenvalue.  The
derivative is the Daleckii–Krein formula Dh(b)[db] = Q (D ∘ Qᵀ db Q) Qᵀ, D_ij = f[li; lj],
b = Q diag(l) Qᵀ.  Everything works on stacks of tensors, shape (..., 3, 3) (numpy ``eigh``).

Derivation and design notes: docs/models.md.
"""
from __future__ import annotations

import numpy as np

SERIES_SWITCH = 1e-2
"""x² below which atanh(x)/x is summed as a series."""

COINCIDENT = 1e-4
"""Relative spread (l3 − l1)/mean below which f[l1; l2; l3] uses its expansion."""


def _atanh_over_x(x2):
    """atanh(x)/x as a function of x² (0 ≤ x² < 1), series near 0."""
    x2 = np.asarray(x2, dtype=float)
    series = 1 + x2 * (1 / 3 + x2 * (1 / 5 + x2 * (1 / 7 + x2 / 9)))
    x = np.sqrt(np.maximum(x2, SERIES_SWITCH))
    exact = np.arctanh(x) / x
    return np.where(x2 <= SERIES_SWITCH, series, exact)


def first_divided_difference(a, b):
    """f[a; b] of f(l) = ½ ln l, l an eigenvalue of b = FFᵀ (dimensionless): Hermite 1/(2a) at
    a = b."""
    a, b = np.asarray(a, dtype=float), np.asarray(b, dtype=float)
    s = a + b
    x = (b - a) / s
    return _atanh_over_x(x * x) / s


def second_divided_difference(l1, l2, l3):
    """f[l1; l2; l3] of f(l) = ½ ln l for l1 ≤ l2 ≤ l3: Hermite −1/(4l²) when all coincide."""
    l1, l2, l3 = (np.asarray(v, dtype=float) for v in (l1, l2, l3))
    m = (l1 + l2 + l3) / 3
    spread = l3 - l1
    close = spread <= COINCIDENT * m
    safe = np.where(close, 1.0, spread)
    general = (first_divided_difference(l2, l3) - first_divided_difference(l1, l2)) / safe
    # expansion about the mean: f''/2 + f''''/24 · h2(d), h2 = Σ d²/2 (Σ d = 0)
    d2 = (l1 - m) ** 2 + (l2 - m) ** 2 + (l3 - m) ** 2
    expansion = -1 / (4 * m**2) - 3 / (48 * m**4) * d2
    return np.where(close, expansion, general)


def hencky_strain(F):
    """h = ln √(F Fᵀ) by the divided-difference form (2.9); F of shape (..., 3, 3)."""
    F = np.asarray(F, dtype=float)
    b = F @ np.swapaxes(F, -1, -2)
    lam = np.linalg.eigvalsh(b)                 # ascending: l1 ≤ l2 ≤ l3
    l1, l2, l3 = lam[..., 0], lam[..., 1], lam[..., 2]
    I = np.eye(3)
    b1 = b - l1[..., None, None] * I
    b2 = b - l2[..., None, None] * I
    return (0.5 * np.log(l1)[..., None, None] * I
            + first_divided_difference(l1, l2)[..., None, None] * b1
            + second_divided_difference(l1, l2, l3)[..., None, None] * (b1 @ b2))


def hencky_strain_and_derivative(F):
    """(h, ∂h/∂F) of F (..., 3, 3): h (..., 3, 3) by (2.9), ∂h_ab/∂F_kL (..., 3, 3, 3, 3)."""
    F = np.asarray(F, dtype=float)
    b = F @ np.swapaxes(F, -1, -2)
    lam, Q = np.linalg.eigh(b)
    D = first_divided_difference(lam[..., :, None], lam[..., None, :])   # D_ij = f[li; lj]
    # G_abcd = Σ_ij Q_ai Q_bj D_ij Q_ci Q_dj: ∂h_ab/∂b_cd for symmetric increments
    G = np.einsum("...ai,...bj,...ij,...ci,...dj->...abcd", Q, Q, D, Q, Q, optimize=True)
    G_sym = G + np.swapaxes(G, -1, -2)          # 2 × the part symmetric in (c, d)
    dh_dF = np.einsum("...abkd,...dl->...abkl", G_sym, F, optimize=True)
    return hencky_strain(F), dh_dF
