"""The Harris near-surface hopper solution and Janssen's bin stress, checked against their own
equations.

Harris (seed ``harris-hopper-flow-model``, §2): the velocity (14)–(15)
satisfies the flow rule (1)–(3) with χ = −π/2, θ = −π/2 − ν; the linear and
exponential stress fields satisfy equilibrium (quasi-static, gravity), the
yield condition σ12 cos(φ+ν) = σ11 sin(φ+ν) and the traction-free surface
inclined at η = φ + ν; the density ρ0 exp(−k t tan ν) satisfies continuity
(7).  Derivatives are central finite differences of the public functions.
Janssen: the profile satisfies its slice equilibrium dσ_v/dz = γ − μ_w K σ_v/R_h.
"""
import math

import numpy as np
import pytest

from fenicsgran import analytic

K_SHEAR, A_EXIT, NU, PHI, RHO, G = 0.8, -0.05, 12.0, 30.0, 1600.0, 9.81
POINTS = [(0.05, -0.1), (0.13, -0.4), (0.3, -0.02)]
H = 1e-6


def grad(f, x1, x2):
    """(∂f/∂x1, ∂f/∂x2) by central differences."""
    return ((f(x1 + H, x2) - f(x1 - H, x2)) / (2 * H), (f(x1, x2 + H) - f(x1, x2 - H)) / (2 * H))


@pytest.mark.parametrize("x1,x2", POINTS)
def test_velocity_satisfies_the_flow_rule(x1, x2):
    v1 = lambda a, b: analytic.harris_velocity(a, b, K_SHEAR, A_EXIT, NU)[0]  # noqa: E731
    v2 = lambda a, b: analytic.harris_velocity(a, b, K_SHEAR, A_EXIT, NU)[1]  # noqa: E731
    (v11, v12), (v21, v22) = grad(v1, x1, x2), grad(v2, x1, x2)
    d11, d22, d12, s12 = v11, v22, 0.5 * (v12 + v21), 0.5 * (v12 - v21)
    nu = math.radians(NU)
    residuals = analytic.harris_flow_rule_residuals(d11, d22, d12, s12, 0.0, -math.pi / 2 - nu, nu)
    assert np.max(np.abs(residuals)) < 1e-8
    # the dilatation rate is k tan ν and the shear is vertical: v1 = 0
    assert d11 + d22 == pytest.approx(K_SHEAR * math.tan(nu), rel=1e-8)
    assert v1(x1, x2) == 0.0
    # a different angle in the flow rule is not satisfied (the check can fail)
    wrong = analytic.harris_flow_rule_residuals(d11, d22, d12, s12, 0.0, -math.pi / 2 - 2 * nu,
                                                2 * nu)
    assert np.max(np.abs(wrong)) > 1e-2


def test_velocity_is_mirrored_about_the_centre_line():
    for x1, x2 in POINTS:
        assert analytic.harris_velocity(-x1, x2, K_SHEAR, A_EXIT,
                                        NU)[1] == analytic.harris_velocity(
            x1, x2, K_SHEAR, A_EXIT, NU)[1]


@pytest.mark.parametrize("x1,x2", POINTS)
def test_density_satisfies_continuity(x1, x2):
    """∂ρ/∂t + ∂(ρ v1)/∂x1 + ∂(ρ v2)/∂x2 = 0 (7), ρ uniform in space."""
    t = 0.7
    rho = analytic.harris_density(t, RHO, K_SHEAR, NU)
    drho_dt = (analytic.harris_density(t + H, RHO, K_SHEAR, NU)
               - analytic.harris_density(t - H, RHO, K_SHEAR, NU)) / (2 * H)
    _, dv2 = grad(lambda a, b: analytic.harris_velocity(a, b, K_SHEAR, A_EXIT, NU)[1], x1, x2)
    assert drho_dt + rho * dv2 == pytest.approx(0.0, abs=1e-6 * rho)
    assert drho_dt / rho == pytest.approx(analytic.harris_density_rate(K_SHEAR, NU), rel=1e-8)


def _check_stress_field(field, surface_x2):
    for x1, x2 in POINTS:
        s11, s12, s22 = field(x1, x2)
        # yield condition relative to the vertical slip direction
        assert (s12 * math.cos(math.radians(PHI + NU)) - s11 * math.sin(math.radians(PHI + NU))
                == pytest.approx(0.0, abs=1e-9 * (1 + abs(s11))))
        # quasi-static equilibrium with gravity (the equations after (15))
        d11 = grad(lambda a, b: field(a, b)[0], x1, x2)
        d12 = grad(lambda a, b: field(a, b)[1], x1, x2)
        d22 = grad(lambda a, b: field(a, b)[2], x1, x2)
        assert d11[0] + d12[1] == pytest.approx(0.0, abs=1e-4)
        assert d12[0] + d22[1] - RHO * G == pytest.approx(0.0, abs=1e-4)
    # traction free on the surface inclined at η = φ + ν
    eta = math.radians(PHI + NU)
    n = np.array([-math.sin(eta), math.cos(eta)])
    for x1 in (0.0, 0.1, 0.25):
        s11, s12, s22 = field(x1, surface_x2(x1))
        traction = np.array([[s11, s12], [s12, s22]]) @ n
        assert np.max(np.abs(traction)) < 1e-8 * RHO * G


@pytest.mark.parametrize("h", [0.0, 0.15])
def test_linear_stress_field(h):
    """Case (a) with C = Bh: the descended surface x2 = x1 tan(φ+ν) − h is traction free."""
    T = math.tan(math.radians(PHI + NU))

    def field(a, b):
        return analytic.harris_linear_stress(a, b, -2.0e4, h, PHI, NU, RHO, G)

    _check_stress_field(field, lambda x1: x1 * T - h)


def test_exponential_stress_field_is_stress_free_at_the_surface_for_b_equal_minus_a():
    T = math.tan(math.radians(PHI + NU))

    def field(a, b):
        return analytic.harris_exponential_stress(a, b, -3.0e3, 3.0e3, 4.0, PHI, NU, RHO, G)

    _check_stress_field(field, lambda x1: x1 * T)
    for x1 in (0.0, 0.2):
        assert np.allclose(field(x1, x1 * T), 0.0, atol=1e-9)


def test_harris_fit_recovers_the_field():
    rng = np.random.default_rng(1)
    x1, x2 = rng.uniform(0, 0.2, 60), rng.uniform(-0.3, 0.0, 60)
    v1, v2 = analytic.harris_velocity(x1, x2, K_SHEAR, A_EXIT, NU)
    fit = analytic.harris_fit(x1, x2, v1, v2, NU)
    assert fit["k"] == pytest.approx(K_SHEAR, rel=1e-10)
    assert fit["A"] == pytest.approx(A_EXIT, rel=1e-10)
    assert fit["r2"] == pytest.approx(1.0, abs=1e-12)
    noisy = analytic.harris_fit(x1, x2, v1, v2 + 0.02 * rng.standard_normal(60), NU)
    assert noisy["r2"] < 0.999


def test_janssen_profile_satisfies_slice_equilibrium():
    gamma, R_h, mu_w, K = RHO * G, 0.2, math.tan(math.radians(20)), 0.4
    z = np.linspace(0.05, 2.0, 9)
    sv = analytic.janssen_vertical_stress(z, gamma, R_h, mu_w, K)
    dz = 1e-6
    dsv = (analytic.janssen_vertical_stress(z + dz, gamma, R_h, mu_w, K)
           - analytic.janssen_vertical_stress(z - dz, gamma, R_h, mu_w, K)) / (2 * dz)
    assert np.allclose(dsv, gamma - mu_w * K * sv / R_h, rtol=1e-7)
    assert analytic.janssen_vertical_stress(50.0, gamma, R_h, mu_w,
                                            K) == pytest.approx(gamma * R_h / (mu_w * K), rel=1e-9)
    assert np.allclose(analytic.janssen_vertical_stress(z, gamma, R_h, 0.0, K), gamma * z)
    fit = analytic.janssen_fit(z, sv, gamma, R_h, mu_w)
    assert fit["K"] == pytest.approx(K, rel=1e-6)
    assert fit["rel_rms"] < 1e-8
    # with a surcharge q0 on the top: the same equilibrium, σ_v(0) = q0, the same saturation
    q0 = 3e3
    loaded = analytic.janssen_vertical_stress(z, gamma, R_h, mu_w, K, surcharge=q0)
    above, below = (analytic.janssen_vertical_stress(zz, gamma, R_h, mu_w, K, surcharge=q0)
                    for zz in (z + dz, z - dz))
    dloaded = (above - below) / (2 * dz)
    assert np.allclose(dloaded, gamma - mu_w * K * loaded / R_h, rtol=1e-7)
    assert analytic.janssen_vertical_stress(0.0, gamma, R_h, mu_w, K, surcharge=q0) == q0
    assert analytic.janssen_vertical_stress(50.0, gamma, R_h, mu_w, K, surcharge=q0) == \
        pytest.approx(gamma * R_h / (mu_w * K), rel=1e-9)
    assert np.allclose(analytic.janssen_vertical_stress(z, gamma, R_h, 0.0, K, surcharge=q0),
                       q0 + gamma * z)


@pytest.mark.parametrize("k", [K_SHEAR, -K_SHEAR])
def test_the_flow_rule_fixes_the_slip_direction_so_the_sign_of_k_fixes_the_dilatation(k):
    """With v1 = 0 the flow rule (1)–(3) has one solution, θ = −π/2 − ν (mod π): the other root
    of (2), θ = −ν, fails (1).  So ∂v2/∂x2 = k tan ν for either sign of k, and a k < 0 (the
    centre line faster than the wall) would compact a dilatant material (ν > 0): the seed's
    k = k(t) > 0 is a condition of the field, not a convention."""
    v2 = lambda a, b: analytic.harris_velocity(a, b, k, A_EXIT, NU)[1]  # noqa: E731
    x1, x2 = POINTS[0]
    (v21, v22) = grad(v2, x1, x2)
    d11, d22, d12, s12 = 0.0, v22, 0.5 * v21, -0.5 * v21
    nu = math.radians(NU)
    for theta in (-math.pi / 2 - nu, math.pi / 2 - nu):
        res = analytic.harris_flow_rule_residuals(d11, d22, d12, s12, 0.0, theta, nu)
        assert np.max(np.abs(res)) < 1e-8
    other = analytic.harris_flow_rule_residuals(d11, d22, d12, s12, 0.0, -nu, nu)
    assert abs(other[1]) < 1e-8 and abs(other[0]) > 0.1 * abs(k)      # (2) holds, (1) fails
    assert d11 + d22 == pytest.approx(k * math.tan(nu), rel=1e-8)
    assert (analytic.harris_density_rate(k, NU) > 0) == (k < 0)        # k < 0: compaction


def test_harris_density_is_predicted_for_plane_flow_with_k_positive_only():
    """The hopper's Harris comparison: −k tan ν for k > 0 in plane flow; for k ≤ 0 or the conical
    hopper no prediction, and a note that says why."""
    from fenicsgran.problems.hopper import harris_density_prediction

    rate, note = harris_density_prediction(K_SHEAR, NU, "plane")
    assert rate == pytest.approx(-K_SHEAR * math.tan(math.radians(NU)), rel=1e-12)
    assert note is None
    for k in (-K_SHEAR, -1.1e-3, 0.0):
        rate, note = harris_density_prediction(k, NU, "plane")
        assert rate is None
        assert "needs k > 0" in note and "plane flow" not in note
    rate, note = harris_density_prediction(K_SHEAR, NU, "conical")
    assert rate is None and "plane flow" in note and "kinematic fit only" in note
    rate, note = harris_density_prediction(-K_SHEAR, NU, "conical")
    assert rate is None and "plane flow" in note and "needs k > 0" in note


def test_wall_janssen_ratios_use_the_fit_window():
    """σ_n/σ_v and |τ_w|/(μ_w σ_n) of the bin-wall cells in the fit's depth window only: cells
    below it (near the converging section) or in the converging section are left out."""
    from fenicsgran.problems.hopper import wall_janssen_ratios

    gamma, R_h, mu_w, K, mob = RHO * G, 0.2, math.tan(math.radians(20)), 0.38, 0.9
    H, y_bottom, window = 0.8, 0.46, 0.12
    zs = np.linspace(0.015, 0.33, 12)
    svs = analytic.janssen_vertical_stress(zs, gamma, R_h, mu_w, K)
    y = np.linspace(0.3, 0.79, 30)                  # wall cells: converging section and bin
    z = H - y
    sn = K * np.interp(z, zs, svs)
    tau = -mob * mu_w * sn                          # the sign of τ_w does not count
    deep = z > window
    sn[deep] *= 1.7                                 # the transition's peak, outside the window
    tau[deep] *= 2.0
    walls = {"y": y.tolist(), "normal_stress": sn.tolist(), "shear_stress": tau.tolist()}
    out = wall_janssen_ratios(walls, zs, svs, H, y_bottom, window, mu_w)
    assert out["wall_ratio_K"] == pytest.approx(K, rel=1e-12)
    assert out["wall_friction_mobilization"] == pytest.approx(mob, rel=1e-12)
    # the whole bin wall would see the peak (the check can fail)
    whole = wall_janssen_ratios(walls, zs, svs, H, y_bottom, 10.0, mu_w)
    assert whole["wall_ratio_K"] > 1.05 * K
    assert wall_janssen_ratios(walls, zs, svs, H, y_bottom, window,
                               0.0)["wall_friction_mobilization"] is None
    assert wall_janssen_ratios(walls, zs, svs, H, 0.9, window, mu_w) == {
        "wall_ratio_K": None, "wall_friction_mobilization": None}
