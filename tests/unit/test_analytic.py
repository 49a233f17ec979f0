"""Closed forms of fenicsgran.analytic against hand values and against an
independent numerical bifurcation analysis (the authority on the sign and
angle conventions of the Rudnicki-Rice formula)."""

import numpy as np
import pytest
from scipy.optimize import minimize_scalar

from fenicsgran import analytic as an

SQ3 = np.sqrt(3.0)


# --------------------------------------------------------------------------- hand values
def test_classical_inclinations_hand_values():
    assert an.coulomb_inclination(30.0) == pytest.approx(60.0)
    assert an.roscoe_inclination(0.0) == pytest.approx(45.0)
    assert an.roscoe_inclination(10.0) == pytest.approx(50.0)
    assert an.arthur_inclination(30.0, 0.0) == pytest.approx(52.5)
    assert an.arthur_inclination(40.0, 10.0) == pytest.approx(57.5)


def test_nikolaevskii_hand_values():
    # Lambda = 0: (2.2) reduces to sin(phi) = alpha, (2.4) to psi = 0.
    assert an.plane_strain_dilatancy_angle(0.0) == pytest.approx(0.0)
    assert an.plane_strain_friction_angle(0.5, 0.0) == pytest.approx(30.0)
    assert an.nikolaevskii_parameters_from_angles(30.0, 0.0) == pytest.approx((0.5, 0.0))
    # Lambda = sqrt(3)/2 is the limit psi = 90 deg: sin(psi) = (sqrt3/2) sqrt(3/(9/4)) = 1.
    assert an.plane_strain_dilatancy_angle(SQ3 / 2) == pytest.approx(90.0)
    # Lambda = 1/2: sin(psi) = 0.5 sqrt(3/2.75)
    assert np.sin(np.radians(an.plane_strain_dilatancy_angle(0.5))) == pytest.approx(
        0.5 * np.sqrt(3 / 2.75))


@pytest.mark.parametrize("phi, psi",
                         [(30, 0), (30, 30), (40, 10), (20, 5), (45, 15), (60, 30), (1, 0.5),
                          (30, -20), (40, -40)])
def test_angles_round_trip(phi, psi):
    alpha, Lambda = an.nikolaevskii_parameters_from_angles(phi, psi)
    assert an.plane_strain_friction_angle(alpha, Lambda) == pytest.approx(phi, abs=1e-10)
    assert an.plane_strain_dilatancy_angle(Lambda) == pytest.approx(psi, abs=1e-10)


def test_plane_strain_reduction_of_the_cone_is_coulomb():
    """(2.2)/(2.4) from first principles: impose d eps_p_33 = 0 on (1.1), (1.3)."""
    alpha, Lambda, H = 0.6, 0.25, 0.0
    tau = 1.0  # sqrt(J2); in-plane principal deviator values c +- R, s33 = -2 Lambda/3
    s33 = -2.0 * Lambda / 3.0 * tau
    c = -s33 / 2.0
    R = np.sqrt(tau**2 - 3.0 * c**2)
    sigma_m = H - tau / alpha  # on the cone (1.1)
    s1, s2 = sigma_m + c + R, sigma_m + c - R  # in-plane principal stresses
    sin_phi = (s1 - s2) / -(s1 + s2 - 2 * H)  # Mohr-Coulomb (2.1)
    assert np.degrees(np.arcsin(sin_phi)) == pytest.approx(an.plane_strain_friction_angle(alpha,
                                                                                          Lambda))
    d1, d2 = (c + R) / (2 * tau) + Lambda / 3, (c - R) / (2 * tau) + Lambda / 3  # flow (1.3)
    assert (d1 + d2) / (d1 - d2) == pytest.approx(
        np.sin(np.radians(an.plane_strain_dilatancy_angle(Lambda))))


@pytest.mark.parametrize("phi", [10.0, 25.0, 30.0, 40.0])
def test_associated_case_matches_classical_plane_strain_drucker_prager(phi):
    """Lambda = alpha: sin(phi) = alpha/sqrt(1 - alpha^2/3), i.e.
    alpha^2 = 3 sin^2 / (3 + sin^2) = 9 tan^2 / (9 + 12 tan^2): the classical
    plane-strain match alpha_DP = tan/sqrt(9 + 12 tan^2) with I1 = 3 sigma_m."""
    t = np.tan(np.radians(phi))
    alpha = 3.0 * t / np.sqrt(9.0 + 12.0 * t**2)
    assert an.plane_strain_friction_angle(alpha, alpha) == pytest.approx(phi, abs=1e-10)
    assert an.plane_strain_dilatancy_angle(alpha) == pytest.approx(phi, abs=1e-10)
    assert an.nikolaevskii_parameters_from_angles(phi, phi) == pytest.approx((alpha, alpha))


@pytest.mark.parametrize("phi, psi",
                         [(0.0, 0.0), (90.0, 0.0), (-5.0, 0.0), (30.0, 31.0), (30.0, -31.0),
                          (np.nan, 0.0)])
def test_invalid_angles_raise(phi, psi):
    with pytest.raises(ValueError):
        an.nikolaevskii_parameters_from_angles(phi, psi)


def test_invalid_nikolaevskii_parameters_raise():
    with pytest.raises(ValueError):
        an.plane_strain_dilatancy_angle(0.9)  # > sqrt(3)/2
    with pytest.raises(ValueError):
        an.plane_strain_friction_angle(1.5, 0.0)  # sin(phi) > 1


# --------------------------------------------------------------------------- N = s_II / tau
def _random_rotation(seed):
    q, r = np.linalg.qr(np.random.default_rng(seed).normal(size=(3, 3)))
    return q * np.sign(np.diag(r))


@pytest.mark.parametrize(
    "principal, expected",
    [
        ((-1.0, -1.0, -3.0), 1 / SQ3),  # axisymmetric compression, tension positive
        ((-1.0, -3.0, -3.0), -1 / SQ3),  # axisymmetric extension
        ((1.0, -1.0, 0.0), 0.0),  # pure shear
        ((-2.0, -4.0, -3.0), 0.0),  # pure shear + pressure
    ],
)
def test_stress_state_parameter_hand_values(principal, expected):
    Q = _random_rotation(1)
    sigma = Q @ np.diag(principal) @ Q.T
    assert an.stress_state_parameter(sigma) == pytest.approx(expected, abs=1e-12)


def test_stress_state_parameter_batch_and_degenerate():
    sig = np.array([np.diag([-1.0, -1.0, -3.0]), np.diag([1.0, -1.0, 0.0]), -2.0 * np.eye(3)])
    N = an.stress_state_parameter(sig.reshape(3, 1, 3, 3))
    assert N.shape == (3, 1)
    assert N[0, 0] == pytest.approx(1 / SQ3) and N[1, 0] == pytest.approx(0.0, abs=1e-14)
    assert np.isnan(N[2, 0])
    # fully plastic plane strain: s33 = -(2 beta/3) tau is the intermediate value
    beta = 0.3
    s = _principal_deviator(an.plane_strain_stress_state_parameter(beta))
    assert s[2] == pytest.approx(-2 * beta / 3) and s[1] < s[2] < s[0]


# --------------------------------------------------------------------------- bifurcation numerics
def _principal_deviator(N):
    """Deviatoric principal values (tau = 1) along (x1, x2, x3) = (least compressive,
    most compressive, intermediate) with s_II = N."""
    d = np.sqrt(4.0 - 3.0 * N**2)
    return np.array([(-N + d) / 2.0, (-N - d) / 2.0, N])


def _isotropic_stiffness(nu, G=1.0):
    lam = 2.0 * G * nu / (1.0 - 2.0 * nu)
    I = np.eye(3)
    return lam * np.einsum("ij,kl->ijkl", I, I) + G * (
        np.einsum("ik,jl->ijkl", I, I) + np.einsum("il,jk->ijkl", I, I)
    )


def _critical_hardening(theta, mu, beta, N, nu):
    """h_crit/G making det(n.D_ep.n) = 0 for the band normal n at angle theta
    [rad] from the most compressive axis x2, in the (x1, x2) plane:
    h = (P:D.n).A_e^-1.(n.D:Q) - P:D:Q with f = sqrt(J2) + mu sigma_m,
    g = sqrt(J2) + beta sigma_m."""
    s = np.diag(_principal_deviator(N))
    I = np.eye(3)
    P, Q = s / 2.0 + mu * I / 3.0, s / 2.0 + beta * I / 3.0  # df/dsigma, dg/dsigma at tau = 1
    D = _isotropic_stiffness(nu)
    n = np.array([np.sin(theta), np.cos(theta), 0.0])
    DQ = np.einsum("ijkl,kl->ij", D, Q)
    PD = np.einsum("ij,ijkl->kl", P, D)
    A_e = np.einsum("i,ijkl,l->jk", n, D, n)
    return (PD @ n) @ np.linalg.solve(A_e, DQ.T @ n) - np.einsum("ij,ij->", P, DQ)


def _tangent_is_singular(theta, h, mu, beta, N, nu):
    """Independent cross-check: det(n.D_ep.n) with the full elastoplastic tangent."""
    s = np.diag(_principal_deviator(N))
    I = np.eye(3)
    P, Q = s / 2.0 + mu * I / 3.0, s / 2.0 + beta * I / 3.0
    D = _isotropic_stiffness(nu)
    DQ, PD = np.einsum("ijkl,kl->ij", D, Q), np.einsum("ij,ijkl->kl", P, D)
    D_ep = D - np.einsum("ij,kl->ijkl", DQ, PD) / (np.einsum("ij,ij->", P, DQ) + h)
    n = np.array([np.sin(theta), np.cos(theta), 0.0])
    det = np.linalg.det(np.einsum("i,ijkl,l->jk", n, D_ep, n))
    return abs(det) / np.linalg.det(np.einsum("i,ijkl,l->jk", n, D, n))


def _numerical_band(mu, beta, N, nu):
    """(inclination [deg], h_crit/G): maximise h_crit over the normal angle.

    The band plane is perpendicular to n, so its angle to the least compressive
    axis x1 equals the angle of n from the most compressive axis x2."""
    thetas = np.radians(np.linspace(0.0, 90.0, 361))
    h = [_critical_hardening(t, mu, beta, N, nu) for t in thetas]
    i = int(np.argmax(h))
    lo, hi = thetas[max(i - 1, 0)], thetas[min(i + 1, len(thetas) - 1)]
    res = minimize_scalar(lambda t: -_critical_hardening(t, mu, beta, N, nu), bounds=(lo, hi),
                          method="bounded", options={"xatol": 1e-10})
    best = max([(res.x, -res.fun), (thetas[i], h[i])], key=lambda p: p[1])
    return np.degrees(best[0]), best[1]


_PLANE = an.plane_strain_stress_state_parameter
_CASES = [
    # (mu, beta, N, nu)
    (0.5, 0.0, 0.0, 0.3),  # phi = 30, psi = 0 (Nikolaevskii), plane strain
    (*an.nikolaevskii_parameters_from_angles(40, 10),
     _PLANE(an.nikolaevskii_parameters_from_angles(40, 10)[1]), 0.3),
    (0.6, 0.2, -0.1, 0.25),
    (0.6, 0.3, 1 / SQ3, 0.25),  # axisymmetric compression
    (0.6, 0.3, -1 / SQ3, 0.25),  # axisymmetric extension
    (0.3, 0.1, 1 / SQ3, 0.45),
    (0.8, 0.0, -1 / SQ3, 0.0),
    (0.2, 0.6, 0.3, 0.1),  # beta > mu
    (0.4, -0.2, 0.0, 0.3),  # contractant
    (0.9, 0.9, -1 / SQ3, 0.1),  # a > 1: normal along the least compressive axis
]


@pytest.mark.parametrize("mu, beta, N, nu", _CASES)
def test_rudnicki_rice_against_numerical_bifurcation(mu, beta, N, nu):
    theta_num, h_num = _numerical_band(mu, beta, N, nu)
    assert an.rudnicki_rice_inclination(mu, beta, N, nu) == pytest.approx(theta_num, abs=1e-4)
    assert an.rudnicki_rice_critical_hardening(mu, beta, N, nu) == pytest.approx(h_num, abs=1e-8)
    # at the predicted angle and modulus the acoustic tensor really is singular
    theta = np.radians(an.rudnicki_rice_inclination(mu, beta, N, nu))
    h = an.rudnicki_rice_critical_hardening(mu, beta, N, nu)
    assert _tangent_is_singular(theta, h, mu, beta, N, nu) < 1e-8


def test_rudnicki_rice_clipping():
    assert an.rudnicki_rice_parameter(0.9, 0.9, -1 / SQ3, 0.1) > 1.0
    assert an.rudnicki_rice_inclination(0.9, 0.9, -1 / SQ3, 0.1) == pytest.approx(90.0)
    assert an.rudnicki_rice_parameter(0.0, -1.8, 1 / SQ3, 0.0) < -1.0
    assert an.rudnicki_rice_inclination(0.0, -1.8, 1 / SQ3, 0.0) == pytest.approx(0.0)
    assert _numerical_band(0.0, -1.8, 1 / SQ3, 0.0)[0] == pytest.approx(0.0, abs=0.1)


@pytest.mark.parametrize("nu", [0.0, 0.25, 0.3, 0.49])
def test_rudnicki_rice_known_limits(nu):
    # Mises (mu = beta = 0) in pure shear: 45 deg, h_crit = 0
    assert an.rudnicki_rice_inclination(0.0, 0.0, 0.0, nu) == pytest.approx(45.0)
    assert an.rudnicki_rice_critical_hardening(0.0, 0.0, 0.0, nu) == pytest.approx(0.0, abs=1e-14)
    # associated flow in fully plastic plane strain (mu = beta, N = -2 mu/3):
    # band at h = 0 along the Coulomb direction of phi from (2.2), for every nu
    for phi in (20.0, 30.0, 40.0):
        alpha, Lambda = an.nikolaevskii_parameters_from_angles(phi, phi)
        N = an.plane_strain_stress_state_parameter(Lambda)
        assert an.rudnicki_rice_inclination(alpha, Lambda, N,
                                            nu) == pytest.approx(an.coulomb_inclination(phi))
        assert an.rudnicki_rice_critical_hardening(alpha, Lambda, N,
                                                   nu) == pytest.approx(0.0, abs=1e-12)
        theta_num, h_num = _numerical_band(alpha, Lambda, N, nu)
        assert theta_num == pytest.approx(an.coulomb_inclination(phi), abs=1e-4)
        assert h_num == pytest.approx(0.0, abs=1e-8)


def test_rudnicki_rice_incompressible_mises_any_stress_state():
    for N in (-1 / SQ3, -0.2, 0.3, 1 / SQ3):
        assert an.rudnicki_rice_inclination(0.0, 0.0, N, 0.5) == pytest.approx(45.0)


def test_predicted_inclinations():
    p = an.predicted_inclinations(30.0, 0.0, mu=0.5, beta=0.0, N=0.0, nu=0.3)
    assert set(p) == {"coulomb", "roscoe", "arthur", "rudnicki_rice"}
    assert p["coulomb"] == pytest.approx(60.0)
    assert p["roscoe"] == pytest.approx(45.0)
    assert p["arthur"] == pytest.approx(52.5)
    # 51.26
    assert p["rudnicki_rice"] == pytest.approx(45.0 + 0.5 * np.degrees(np.arcsin(1.3 / 6.0)))
    # defaults: Nikolaevskii parameters of the angles and the plane-strain N
    assert an.predicted_inclinations(30.0,
                                     0.0)["rudnicki_rice"] == pytest.approx(p["rudnicki_rice"])
    q = an.predicted_inclinations(40.0, 10.0, nu=0.3)
    alpha, Lambda = an.nikolaevskii_parameters_from_angles(40.0, 10.0)
    assert q["rudnicki_rice"] == pytest.approx(_numerical_band(alpha, Lambda, -2 * Lambda / 3,
                                                               0.3)[0], abs=1e-4)
