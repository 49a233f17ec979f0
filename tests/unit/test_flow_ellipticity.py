"""Loss of ellipticity of the steady flow equations (:func:`fenicsgran.flow.ellipticity_margin`).

The closed form is checked against a brute-force principal symbol: the stress of the law is
differentiated by central differences, the 2 × 2 symbol of the tangential momentum, the normal
momentum and the isochoric constraint is built for 3,600 wave normals, and its largest
determinant is compared.  The brute-force procedure itself is checked against the published
criterion of Barker, Schaeffer, Bohórquez & Gray (2015) for the μ(I) rheology.
"""

from __future__ import annotations

import numpy as np
import pytest

from fenicsgran.flow import ellipticity_margin

ANGLES = np.linspace(0.0, np.pi, 3600, endpoint=False)


def regularized_law(mu, H, eta, delta, width, hoop):
    """The flowing law of :class:`fenicsgran.flow.SteadyFlow`: in-plane s(D, p) and η_eff."""
    def eta_eff(D, p):
        x = p + H
        P = 0.5 * (x + np.sqrt(x * x + width**2))
        rate = np.sqrt(2.0 * (np.sum(D * D) + hoop**2) + delta**2)
        return mu * P / rate + eta

    return (lambda D, p: 2.0 * eta_eff(D, p) * D), eta_eff


def mu_of_I_law(mu_s, mu_2, I0, d, rho):
    """The μ(I) rheology (Jop, Forterre & Pouliquen 2006) in plane flow: s = 2 μ(I) p D/γ̇."""
    def eta_eff(D, p):
        rate = np.sqrt(2.0 * np.sum(D * D))
        I = rate * d / np.sqrt(p / rho)
        mu = mu_s + (mu_2 - mu_s) / (I0 / I + 1.0)
        return mu * p / rate

    return (lambda D, p: 2.0 * eta_eff(D, p) * D), eta_eff


def brute_force_margin(stress, eta_eff, D, p, h=1e-6):
    """max over the wave normals n of det A(n)/η_eff, A the 2 × 2 principal symbol for (V, Π):
    v' = V t e^{ik n·x}, p' = ik Π e^{ik n·x}, t ⊥ n, from central differences of the stress."""
    scale_D = max(np.abs(D).max(), 1e-12)
    ds_dp = (stress(D, p + h * p) - stress(D, p - h * p)) / (2 * h * p)
    dets = []
    for a in ANGLES:
        n, t = np.array([np.cos(a), np.sin(a)]), np.array([-np.sin(a), np.cos(a)])
        E = 0.5 * (np.outer(n, t) + np.outer(t, n))
        dS = (stress(D + h * scale_D * E, p) - stress(D - h * scale_D * E, p)) / (2 * h * scale_D)
        A = np.array([[t @ dS @ n, t @ ds_dp @ n],
                      [n @ dS @ n, n @ ds_dp @ n - 1.0]])
        dets.append(np.linalg.det(A))
    return max(dets) / eta_eff(D, p)


def random_states(n, seed, axisymmetric):
    rng = np.random.default_rng(seed)
    for _ in range(n):
        rate = 10.0 ** rng.uniform(-3, 1.5)                      # 1e-3 … 30 1/s
        theta = rng.uniform(0, np.pi)
        hoop = rng.uniform(-1, 1) * rate if axisymmetric else 0.0
        m = -0.5 * hoop                                          # tr D + hoop = 0
        R = np.array([[np.cos(theta), -np.sin(theta)], [np.sin(theta), np.cos(theta)]])
        D = m * np.eye(2) + rate * R @ np.diag([1.0, -1.0]) @ R.T
        yield D, hoop, 10.0 ** rng.uniform(1, 4)                 # p: 10 Pa … 10 kPa


@pytest.mark.parametrize("axisymmetric", [False, True])
@pytest.mark.parametrize("mu, H, eta, delta", [(0.38, 0.0, 0.1, 0.01), (0.72, 0.0, 0.1, 0.16),
                                                (0.72, 200.0, 5.0, 1.0), (0.5, 0.0, 50.0, 0.01)])
def test_closed_form_is_the_largest_determinant_of_the_symbol(axisymmetric, mu, H, eta, delta):
    seed = int(100 * mu + 10 * eta) + axisymmetric
    for i, (D, hoop, p) in enumerate(random_states(12, seed, axisymmetric)):
        stress, eta_eff = regularized_law(mu, H, eta, delta, 1.0, hoop)
        expected = brute_force_margin(stress, eta_eff, D, p)
        got = ellipticity_margin(D[0, 0], D[0, 1], D[1, 1], hoop, p, friction=mu, adhesion=H,
                                 viscosity=eta, regularization=delta, pressure_width=1.0)
        assert float(got) == pytest.approx(expected, abs=2e-5, rel=1e-4), (i, D, hoop, p)


def test_a_newtonian_fluid_is_elliptic_and_rigid_zones_are_too():
    common = dict(adhesion=0.0, viscosity=0.1, regularization=0.01, pressure_width=1.0)
    assert ellipticity_margin(1.0, 0.3, -1.0, 0.0, 1e3, friction=0.0, **common) == \
        pytest.approx(-1.0)
    # γ̇ ≪ δ: the regularized law is a Newtonian fluid of viscosity μP/δ
    rigid = ellipticity_margin(1e-5, 0.0, -1e-5, 0.0, 1e3, friction=0.72, **common)
    assert rigid < -0.9


@pytest.mark.parametrize("mu", [0.2, 0.38, 0.72])
def test_plane_flow_loses_ellipticity_at_barkers_bound(mu):
    """δ → 0, plane flow: lost exactly where μ² ≥ 4 r (1 − r), r = ηγ̇/(μp + ηγ̇)."""
    p, rate = 1e3, 1.0          # γ̇ = 2 g = 2 for D = diag(1, −1)
    for r in np.linspace(0.002, 0.6, 150):
        eta = r * mu * p / (2.0 * rate * (1 - r))   # ηγ̇/(μp + ηγ̇) = r with γ̇ = 2
        margin = ellipticity_margin(rate, 0.0, -rate, 0.0, p, friction=mu, adhesion=0.0,
                                    viscosity=eta, regularization=1e-9, pressure_width=1e-9)
        expected = mu**2 / (4 * (1 - r)) - r
        assert float(margin) == pytest.approx(expected, abs=1e-9)
        assert (margin >= 0) == (mu**2 >= 4 * r * (1 - r))


@pytest.mark.parametrize("I", [1e-3, 1e-2, 0.05, 0.2, 0.5, 2.0])
def test_the_brute_force_symbol_reproduces_barkers_criterion_for_mu_of_I(I):
    """Barker et al. (2015): μ(I) in 2D is ill-posed where 4c² − 4c + μ²(1 − c/2)² > 0,
    c = Iμ′(I)/μ(I) — checks the brute-force symbol of this module against the literature."""
    mu_s, mu_2, I0, d, rho, p = np.tan(np.radians(20.9)), np.tan(np.radians(32.76)), 0.279, \
        1e-3, 2500.0, 1e3
    rate = I * np.sqrt(p / rho) / d
    D = 0.5 * rate * np.diag([1.0, -1.0])        # γ̇ = √(2 D:D) = rate
    stress, eta_eff = mu_of_I_law(mu_s, mu_2, I0, d, rho)
    mu = mu_s + (mu_2 - mu_s) / (I0 / I + 1.0)
    c = I * (mu_2 - mu_s) * I0 / (I0 + I) ** 2 / mu
    barker = 4 * c**2 - 4 * c + mu**2 * (1 - c / 2) ** 2
    margin = brute_force_margin(stress, eta_eff, D, p)
    assert (margin >= 0) == (barker > 0), (margin, barker)
    # and the margin is the same quadratic's maximum: μ̃²/(4(1 − c)) − c with μ̃ = μ(1 − c/2)
    assert margin == pytest.approx((mu * (1 - c / 2)) ** 2 / (4 * (1 - c)) - c, abs=1e-5)
