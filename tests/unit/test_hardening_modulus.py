"""Rudnicki–Rice's plastic modulus h of the Nikolaevskii–Perzyna model against the stress path.

h is defined by P:dσ = h dγ along plastic flow (P = ∂f/∂σ = s/(2√J2) + α/3 I of the cone
f = √J2 + α(σ_m − H), dγ the equivalent plastic shear strain).  The model states h in closed
form (``hardening_modulus``: −α h_s for the adhesion softening, −(σ_m − H)(α* − α0)Λ/e_p* for
the friction softening of (4.3)–(4.4)).  These tests measure P:Δσ/Δγ on the stress path that
the return mapping produces in a drained triaxial test and in simple shear, nearly rate
independent (η/Δt small beside the moduli), and compare.  This is the h that `biaxial` and
`cylinder` report as ``onset.hardening_over_G`` beside Rudnicki–Rice's h_crit/G.
"""
import numpy as np
import pytest

from fenicsgran.materials import point
from fenicsgran.materials.cone import mean_stress, sqrt_J2
from fenicsgran.materials.nikolaevskii import NikolaevskiiConfig, NikolaevskiiPerzyna


def _measured_modulus(stress, alpha, gamma_p):
    """(P:Δσ/Δγ over each step, Δγ of the steps that flowed after a step that flowed): P with
    the step's mean α.  The first plastic step is left out (0 there): part of it is elastic."""
    J = np.array([sqrt_J2(s) for s in stress])
    sm = np.array([mean_stress(s) for s in stress])
    a_mid = 0.5 * (alpha[1:] + alpha[:-1])
    dgamma = np.diff(gamma_p)
    dgamma[1:] *= dgamma[:-1] > 0
    dgamma[0] = 0.0
    with np.errstate(divide="ignore", invalid="ignore"):
        return (np.diff(J) + a_mid * np.diff(sm)) / dgamma, dgamma


@pytest.mark.parametrize("phi, psi, h_s", [(30.0, 0.0, 5e6), (40.0, 10.0, 2e6),
                                           (30.0, -20.0, 5e6)])
def test_adhesion_softening_modulus_is_minus_alpha_hs_then_zero(phi, psi, h_s):
    m = NikolaevskiiPerzyna(NikolaevskiiConfig(
        variant="constant_angles", E=50e6, nu=0.3, phi_deg=phi, psi_deg=psi, H=100e3,
        H_residual=20e3, softening=h_s, viscosity=1e3))
    r = point.drained_triaxial(m, 100e3, -0.03, 1500, 1e-5)
    measured, dgamma = _measured_modulus(r.stress, r.alpha, r.gamma_p)
    H = np.maximum(100e3 - h_s * r.gamma_p, 20e3)
    softening = (dgamma > 1e-7) & (H[1:] > 20e3) & (H[:-1] > 20e3)
    residual = (dgamma > 1e-7) & (H[:-1] <= 20e3)
    assert softening.sum() > 50 and residual.sum() > 50   # the path crosses both regimes
    h_model = 0.5 * (r.hardening_modulus[1:] + r.hardening_modulus[:-1])
    assert h_model[softening] == pytest.approx(-m.alpha_const * h_s, rel=1e-12)
    np.testing.assert_allclose(measured[softening], -m.alpha_const * h_s, rtol=1e-3)
    assert np.abs(measured[residual]).max() < 1e-3 * m.alpha_const * h_s
    assert np.all(r.hardening_modulus[1:][residual] == 0.0)


def test_friction_softening_modulus_follows_the_dilatancy():
    """The hardening variant (4.3)–(4.4): α softens from α0 to α* as e_p grows to e_p*, at a
    rate set by the dilatancy Λ(α), which vanishes at α*: h < 0 and tends to 0 as the sand
    approaches the critical state (χ → 1, which Λ(α*) = 0 makes asymptotic)."""
    m = NikolaevskiiPerzyna(NikolaevskiiConfig(variant="hardening", E=50e6, nu=0.3,
                                               alpha0=0.80, alpha_star=0.72, ep_star=0.01,
                                               H=0.0, viscosity=1e3))
    r = point.simple_shear(m, 100e3, 0.4, 4000, 1e-5)
    measured, dgamma = _measured_modulus(r.stress, r.alpha, r.gamma_p)
    h_model = 0.5 * (r.hardening_modulus[1:] + r.hardening_modulus[:-1])
    chi = r.chi
    softening = (dgamma > 1e-7) & (chi[:-1] > 0.02) & (chi[1:] < 0.98)
    assert softening.sum() > 100
    assert np.all(h_model[softening] < 0)
    # the update is semi-explicit (α from the start of the step): first order in the step,
    # 0.23 % here (0.45 % with 2,000 steps, 0.11 % with 8,000)
    np.testing.assert_allclose(measured[softening], h_model[softening], rtol=5e-3)
    # the closed form's value: −(σ_m − H)(α* − α0)Λ/e_p*
    sm = np.array([mean_stress(s) for s in r.stress])
    expected = -(sm - 0.0) * (0.72 - 0.80) * r.Lambda / 0.01
    plastic = (np.diff(r.gamma_p, prepend=0.0) > 1e-7) & (chi > 0.0) & (chi < 1.0)
    np.testing.assert_allclose(r.hardening_modulus[plastic], expected[plastic], rtol=1e-12)
    # near the critical state both vanish
    assert chi[-1] > 0.99
    assert abs(r.hardening_modulus[-1]) < 0.01 * np.abs(h_model[softening]).max()
    assert abs(measured[-1]) < 0.01 * np.abs(h_model[softening]).max()


def test_hardening_modulus_of_the_weak_zone_scales_with_its_strength():
    m = NikolaevskiiPerzyna(NikolaevskiiConfig(variant="constant_angles", phi_deg=30.0,
                                               H=100e3, softening=4e6))
    sigma = -100e3 * np.eye(3)
    h1 = m.hardening_modulus(sigma, np.zeros((3, 3)), np.asarray(0.0))
    h_weak = m.hardening_modulus(sigma, np.zeros((3, 3)), np.asarray(0.0), strength=0.9)
    assert h_weak == pytest.approx(0.9 * h1)
    assert h1 == pytest.approx(-m.alpha_const * 4e6)
