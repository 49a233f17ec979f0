"""Hencky strain of a general 3×3 F by the divided-difference form (2.9) and its derivative.

References: scipy's matrix logarithm (an independent algorithm: inverse
scaling and squaring) for h = ½ ln(F Fᵀ), and central finite differences of
it for ∂h/∂F — at F = I, at double eigenvalues, and at general F.
"""
import decimal

import numpy as np
import pytest
import scipy.linalg

from fenicsgran.materials import log_strain
from fenicsgran.materials.hencky_cone import hencky_strain, hencky_strain_block
from fenicsgran.materials.ops import NUMPY


def logm_strain(F):
    return 0.5 * scipy.linalg.logm(F @ F.T).real


def rotation(axis, angle):
    axis = np.asarray(axis, float) / np.linalg.norm(axis)
    K = np.array([[0, -axis[2], axis[1]], [axis[2], 0, -axis[0]], [-axis[1], axis[0], 0]])
    return scipy.linalg.expm(angle * K)


RNG = np.random.default_rng(7)
CASES = {
    "identity": np.eye(3),
    "isotropic_compaction": 0.9 * np.eye(3),
    "uniaxial_double_eigenvalue": np.diag([1.0, 1.0, 0.8]),
    "rotated_uniaxial": rotation([1, 2, 3], 0.7) @ np.diag([1.25, 1.0, 1.0]),
    "nearly_coincident": np.diag([1.0, 1.0 + 3e-6, 1.0 - 2e-6]),
    "large_shear": np.array([[1.0, 2.5, 0.3], [0.0, 1.1, 0.0], [0.2, 0.0, 0.9]]),
    "random": np.eye(3) + 0.4 * RNG.standard_normal((3, 3)),
}


@pytest.mark.parametrize("name", CASES)
def test_divided_difference_form_is_the_matrix_logarithm(name):
    F = CASES[name]
    assert np.linalg.det(F) > 0
    assert np.allclose(log_strain.hencky_strain(F), logm_strain(F), rtol=0, atol=1e-12)


@pytest.mark.parametrize("name", CASES)
def test_derivative_matches_finite_differences(name):
    F = CASES[name]
    _, dh = log_strain.hencky_strain_and_derivative(F)
    eps = 1e-6
    fd = np.zeros((3, 3, 3, 3))
    for k in range(3):
        for L in range(3):
            dF = np.zeros((3, 3))
            dF[k, L] = eps
            fd[:, :, k, L] = (logm_strain(F + dF) - logm_strain(F - dF)) / (2 * eps)
    assert np.max(np.abs(dh - fd)) < 1e-8


def test_derivative_at_rest_is_the_symmetric_gradient():
    """At F = I (triple eigenvalue) dh = sym dF exactly: the small-strain limit."""
    _, dh = log_strain.hencky_strain_and_derivative(np.eye(3))
    I = np.eye(3)
    sym = 0.5 * (np.einsum("ak,bl->abkl", I, I) + np.einsum("al,bk->abkl", I, I))
    assert np.allclose(dh, sym, rtol=0, atol=1e-15)


def _divided_differences_50_digits(a, b, c):
    """f[a; b] and f[a; b; c] of f = ½ ln in 50-digit decimal arithmetic (distinct nodes)."""
    with decimal.localcontext() as ctx:
        ctx.prec = 50
        a, b, c = (decimal.Decimal(x) for x in (a, b, c))
        f = lambda x: x.ln() / 2  # noqa: E731
        ab, bc = (f(b) - f(a)) / (b - a), (f(c) - f(b)) / (c - b)
        return float(ab), float((bc - ab) / (c - a))


def test_hermite_limits_of_the_divided_differences():
    """f[l; l] = 1/(2l), f[l; l; l] = −1/(4l²) (seed after (2.9)), and no cancellation near them.

    Nearly coincident nodes (relative spacing 1e-9 … 1e-1, on both sides of the
    switches to the series and the expansion) are checked against the
    differences in 50-digit arithmetic.
    """
    for lam in (0.5, 1.0, 3.0):
        assert log_strain.first_divided_difference(lam, lam) == pytest.approx(1 / (2 * lam),
                                                                              rel=1e-15)
        assert log_strain.second_divided_difference(lam, lam,
                                                    lam) == pytest.approx(-1 / (4 * lam**2),
                                                                          rel=1e-15)
        for d in (1e-9, 1e-7, 3e-5, 1e-4, 3e-4, 1e-2, 0.1, 0.5):
            a, b, c = lam, lam * (1 + d), lam * (1 + 2.5 * d)
            ref_ab, ref_abc = _divided_differences_50_digits(a, b, c)
            assert log_strain.first_divided_difference(a, b) == pytest.approx(ref_ab, rel=1e-13)
            assert log_strain.second_divided_difference(a, b, c) == pytest.approx(ref_abc,
                                                                                  rel=1e-10)


def test_objectivity_and_isotropy():
    """h(R F) = R h(F) Rᵀ (frame) and h(F R) = h(F) (b does not see a reference rotation)."""
    F = CASES["large_shear"]
    R = rotation([0.3, -1, 2], 1.1)
    h = log_strain.hencky_strain(F)
    assert np.allclose(log_strain.hencky_strain(R @ F), R @ h @ R.T, atol=1e-12)
    assert np.allclose(log_strain.hencky_strain(F @ R), h, atol=1e-12)


def test_stacks_and_the_block_form_agree():
    """A stack of block-structured F: the general (2.9) equals the UFL block form's numpy twin."""
    Fs = np.array([np.eye(3), [[1.2, 0.7, 0], [0.1, 0.9, 0], [0, 0, 1.05]],
                   [[1.0, 2.0, 0], [0, 1.0, 0], [0, 0, 1.0]]])
    general = log_strain.hencky_strain(Fs)
    assert general.shape == (3, 3, 3)
    assert np.allclose(general, hencky_strain_block(Fs, NUMPY), atol=1e-12)
    assert np.allclose(hencky_strain(Fs, NUMPY), general, atol=0)
