"""Material-point paths of the Nikolaevskii–Perzyna model against closed forms.

Tension positive in the code; the triaxial series are reported compression
positive (see fenicsgran.materials.point).  Drucker–Prager cone
f = √J2 + α(σ_m − H); Perzyna dγ/dt = ⟨f⟩/η.
"""
import math

import numpy as np
import pytest

from fenicsgran import analytic
from fenicsgran.materials import point
from fenicsgran.materials.nikolaevskii import NikolaevskiiConfig, NikolaevskiiPerzyna
from fenicsgran.materials.cone import drucker_prager_yield

SQ3 = math.sqrt(3.0)


def constant_angle_material(**kw):
    base = dict(variant="constant_angles", E=50e6, nu=0.3, phi_deg=30.0, psi_deg=10.0,
                viscosity=1e5, H=10e3)
    base.update(kw)
    return NikolaevskiiPerzyna(NikolaevskiiConfig(**base))


# --------------------------------------------------------------------------- 1. relaxation
def _overstressed_start(m, p0=100e3):
    """σ0 = −p0 I + τ(x⊗y + y⊗x) with √J2 = τ = 1.5 α (p0 + H): outside the cone, far from the
    apex."""
    tau = 1.5 * m.alpha_const * (p0 + m.cfg.H)
    sigma0 = -p0 * np.eye(3)
    sigma0[0, 1] = sigma0[1, 0] = tau
    return sigma0


def test_relaxation_backward_euler_factor_is_exact():
    """Fixed strain: the trial of step n+1 is σ_n, so the cone return gives
    f_{n+1} = (η/Δt) dγ = (η/Δt) f_n / (G + αKΛ + η/Δt) = f_n / (1 + (G + αKΛ) Δt/η)."""
    m = constant_angle_material()
    c = m.G + m.alpha_const * m.K * m.Lambda_const
    t_c = m.cfg.viscosity / c
    dt = 0.2 * t_c
    sigma0 = _overstressed_start(m)
    r = point.relaxation(m, sigma0, np.zeros((3, 3)), None, dt, 20)
    assert r.overstress[0] == pytest.approx(drucker_prager_yield(sigma0, m.alpha_const, m.cfg.H))
    assert r.overstress[0] > 0
    factor = 1.0 / (1.0 + c * dt / m.cfg.viscosity)
    ratio = r.overstress[1:] / r.overstress[:-1]
    np.testing.assert_allclose(ratio, factor, rtol=1e-10, atol=0)
    # the overstress is the viscous one: f = η dγ/dt
    np.testing.assert_allclose(r.overstress[1:], m.cfg.viscosity * r.plastic_strain_rate[1:],
                               rtol=1e-10)
    # the deviator direction is kept (radial relaxation), σ_m falls by K Λ γ^p
    s = r.stress - np.trace(r.stress, axis1=1, axis2=2)[:, None, None] / 3 * np.eye(3)
    np.testing.assert_allclose(s[:, 0, 0], 0.0, atol=1e-6)
    sm = np.trace(r.stress, axis1=1, axis2=2) / 3
    np.testing.assert_allclose(sm, -100e3 - m.K * m.Lambda_const * r.gamma_p, rtol=1e-12)


def test_relaxation_converges_to_exponential_first_order():
    """Continuous Perzyna at fixed strain: df/dt = −(n:C:m) f/η = −(G + αKΛ) f/η, so
    f = f0 exp(−t/t_c), t_c = η/(G + αKΛ).  Backward Euler: f0 (1 + x)^(−T/(x t_c)),
    x = Δt/t_c, relative error ≈ (T/t_c) x/2 → 0 linearly in Δt."""
    m = constant_angle_material()
    t_c = m.cfg.viscosity / (m.G + m.alpha_const * m.K * m.Lambda_const)
    T = 2.0 * t_c
    sigma0 = _overstressed_start(m)
    errors = []
    for x in (0.1, 0.05, 0.025):
        n = int(round(T / (x * t_c)))
        r = point.relaxation(m, sigma0, np.zeros((3, 3)), None, x * t_c, n)
        exact = r.overstress[0] * math.exp(-T / t_c)
        rel = (r.overstress[-1] - exact) / exact
        assert rel > 0  # backward Euler relaxes too slowly
        assert rel == pytest.approx(x * (T / t_c) / 2, rel=0.1)
        errors.append(rel)
    assert errors[0] / errors[1] == pytest.approx(2.0, rel=0.06)
    assert errors[1] / errors[2] == pytest.approx(2.0, rel=0.06)


# --------------------------------------------------------------------------- 2. triaxial
P0 = 100e3
RATE = 1e-3


def _delta_rate_independent(alpha, H, p0=P0):
    """σ_lat = −p0, σ_ax = −p0 − Δ: √J2 = Δ/√3, σ_m = −p0 − Δ/3, f = 0
    ⇒ Δ = α(p0 + H)/(1/√3 − α/3)."""
    return alpha * (p0 + H) / (1 / SQ3 - alpha / 3)


def _delta_steady(alpha, Lam, H, eta, rate=RATE, p0=P0):
    """Steady plastic flow at |dε_zz/dt| = rate: all of it plastic, dε_zz = dγ(−1/√3 + Λ/3), so
    f = η dγ/dt = η rate/(1/√3 − Λ/3) and Δ = Δ_RI + η rate / ((1/√3 − Λ/3)(1/√3 − α/3))."""
    return (_delta_rate_independent(alpha, H, p0)
            + eta * rate / ((1 / SQ3 - Lam / 3) * (1 / SQ3 - alpha / 3)))


@pytest.mark.parametrize("psi", [0.0, 10.0])
def test_triaxial_plateau_rate_independent_limit(psi):
    H = 10e3
    plateaus = {}
    for eta in (1e2, 1e3, 1e4, 1e5):
        m = constant_angle_material(psi_deg=psi, viscosity=eta, H=H)
        r = point.drained_triaxial(m, P0, -0.02, 100, RATE)
        # lateral stress control held, axial strain as prescribed, compression positive
        np.testing.assert_allclose(r.stress[:, 0, 0], -P0, rtol=0, atol=1e-10 * P0)
        np.testing.assert_allclose(r.stress[:, 1, 1], -P0, rtol=0, atol=1e-10 * P0)
        np.testing.assert_allclose(r.axial_strain, np.linspace(0, 0.02, 101), atol=1e-15)
        np.testing.assert_allclose(r.deviator, r.axial_stress - P0, rtol=0, atol=2e-10 * P0)
        assert r.time[-1] == pytest.approx(0.02 / RATE)
        q = r.deviator
        assert np.ptp(q[-20:]) < 1e-9 * q[-1]  # perfectly plastic plateau
        plateaus[eta] = q[-1]
        a, L = m.alpha_const, m.Lambda_const
        assert q[-1] == pytest.approx(_delta_steady(a, L, H, eta), rel=1e-9)
    q_ri = _delta_rate_independent(m.alpha_const, H)
    print(f"psi={psi}: closed form Δ_RI = {q_ri:.6g} Pa; plateaus", plateaus)
    assert plateaus[1e3] == pytest.approx(q_ri, rel=1e-3)
    assert plateaus[1e2] == pytest.approx(q_ri, rel=1e-4)
    # the overstress of the plateau is linear in η (η → 0: rate independence)
    over = (np.array([plateaus[e] - q_ri for e in (1e2, 1e3, 1e4, 1e5)])
            / np.array([1e2, 1e3, 1e4, 1e5]))
    assert np.all(over > 0)
    np.testing.assert_allclose(over, over[0], rtol=1e-5)


def test_contracting_cone_plateau_matches_the_closed_form():
    """ψ = −20° (Λ < 0, a loose, contracting state): the same steady plateau, Δ_RI plus the
    overstress η rate/((1/√3 − Λ/3)(1/√3 − α/3)), with the specimen compacting."""
    for eta in (1e2, 1e4):
        m = constant_angle_material(psi_deg=-20.0, viscosity=eta, H=10e3)
        assert m.Lambda_const < 0
        r = point.drained_triaxial(m, P0, -0.02, 100, RATE)
        q = r.deviator
        assert np.ptp(q[-20:]) < 1e-9 * q[-1]
        assert q[-1] == pytest.approx(_delta_steady(m.alpha_const, m.Lambda_const, 10e3, eta),
                                      rel=1e-9)
        assert r.volume_strain[-1] < r.volume_strain[-21] < 0


# --------------------------------------------------------------------------- 3. simple shear
def hardening_material(**kw):
    base = dict(variant="hardening", E=50e6, nu=0.3, alpha0=0.80, alpha_star=0.72, ep_star=0.005,
                viscosity=1e2, H=0.0)
    base.update(kw)
    return NikolaevskiiPerzyna(NikolaevskiiConfig(**base))


def test_simple_shear_dense_sand_reaches_critical_state():
    """Seed §5: at the critical state (Λ = 0, α = α*) the plastic flow ε̇^p_xx = ε̇^p_zz = 0
    forces s_xx = s_zz = 0, so σ_xx = σ_yy (L = 1), √J2 = |τ| and f = 0 ⇒ τ/σn = α*
    (+ the viscous η γ̇/σn).  Dense sand (α0 > α*): first yield of the isotropic
    start at τ/σn = α0, the peak lies above α*."""
    sn, g_rate = 100e3, 1e-3
    m = hardening_material()
    r = point.simple_shear(m, sn, 0.3, 600, g_rate)
    a_star = m.alpha_star
    np.testing.assert_allclose(r.stress[:, 1, 1], -sn, rtol=0, atol=1e-10 * sn)
    np.testing.assert_allclose(r.strain[:, 0, 0], 0.0)
    np.testing.assert_allclose(r.strain[:, 2, 2], 0.0)
    final = r.stress_ratio[-1]
    print(f"τ/σn: peak {r.stress_ratio.max():.5f} at γ = "
          f"{r.shear_strain[r.stress_ratio.argmax()]:.4f}, final {final:.6f}, α* = {a_star}; χ = "
          f"{r.chi[-1]:.5f}, Λ = {r.Lambda[-1]:.2e}, ε_yy = {r.normal_strain[-1]:.6f}")
    assert final == pytest.approx(a_star, rel=1e-3)
    assert final > a_star  # approached from the dense side
    assert r.chi[-1] > 0.999 and r.chi[-1] <= 1.0
    assert 0 <= r.Lambda[-1] < 1e-4
    # L → 1: the lateral stresses return to σn
    assert -r.stress[-1, 0, 0] / sn == pytest.approx(1.0, abs=2e-4)
    # dilation stops: ε_yy → e_p* (elastic volume change negligible at the end)
    assert r.normal_strain[-1] == pytest.approx(m.cfg.ep_star, rel=1e-3)
    tail = r.normal_strain[-60:]
    assert np.ptp(tail) < 2e-3 * r.normal_strain[-1]
    assert np.all(np.diff(r.normal_strain) >= -1e-15)  # monotone dilation
    # overshoot of the dense sand: the peak is at least the first yield α0, above α*
    peak = r.stress_ratio.max()
    assert peak >= m.cfg.alpha0 - 1e-6
    assert peak > 1.1 * a_star
    assert r.shear_strain[r.stress_ratio.argmax()] < 0.05


def test_simple_shear_matches_seed_rigid_plastic_relations():
    """Seed (5.2), (5.3) and (5.4)/(5.5) in the rigid-plastic limit (stiff elasticity):
    L = σ_xx/σ_yy = (3 + 2αΛ)/(3 − 4αΛ), k = τ/σn = (1/3)√(α²(1+2L)² − 3(1−L)²)
    = cos ν sin φ/(1 − sin ν sin φ) with φ, ν from (2.2), (2.4), and the layer
    dilates as dε_yy/dγ = tan ν (velocity field (5.4))."""
    sn = 100e3
    m = hardening_material(E=5e9)
    r = point.simple_shear(m, sn, 0.2, 800, 1e-3)
    checked = 0
    for k in (150, 300, 500, 700):
        a, L = r.alpha[k - 1], r.Lambda[k - 1]  # the values in force during step k
        Lr = (3 + 2 * a * L) / (3 - 4 * a * L)
        k53 = math.sqrt(a**2 * (1 + 2 * Lr) ** 2 - 3 * (1 - Lr) ** 2) / 3
        phi = math.radians(analytic.plane_strain_friction_angle(a, L))
        nu = math.radians(analytic.plane_strain_dilatancy_angle(L))
        k55 = math.cos(nu) * math.sin(phi) / (1 - math.sin(nu) * math.sin(phi))
        assert k53 == pytest.approx(k55, rel=1e-12)
        assert r.stress_ratio[k] == pytest.approx(k53, rel=2e-4)
        assert -r.stress[k, 0, 0] / sn == pytest.approx(Lr, rel=2e-4)
        assert r.stress[k, 2, 2] == pytest.approx(r.stress[k, 0, 0], rel=1e-9)
        dedg = ((r.normal_strain[k] - r.normal_strain[k - 1])
                / (r.shear_strain[k] - r.shear_strain[k - 1]))
        assert dedg == pytest.approx(math.tan(nu), rel=5e-3)
        checked += L > 1e-3
    assert checked >= 3  # the comparisons were made while the sand still dilates


@pytest.mark.parametrize("psi", [0.0, 10.0])
def test_steep_cone_has_a_simple_shear_limit(psi):
    """A steep triaxial-compression cone (φ = 45°: α = 1.07 > 1, so (2.2) has no plane-strain
    angle) still has the limit ratio (5.5), k = cos ν sin φ/(1 − sin ν sin φ) with sin φ, sin ν
    of (2.2), (2.4): k = α at Λ = 0, and the material point reaches it in simple shear."""
    m = constant_angle_material(cone_match="triaxial_compression", phi_deg=45.0, psi_deg=psi,
                                H=0.0, E=5e9)
    a, L = m.alpha_const, m.Lambda_const
    assert a > 1.0
    k = m.simple_shear_limit_ratio()
    sphi = a * math.sqrt(3 * (3 - L**2)) / (3 - a * L)
    snu = L * math.sqrt(3 / (3 - L**2))
    assert k == pytest.approx(math.sqrt(1 - snu**2) * sphi / (1 - snu * sphi), rel=1e-12)
    if psi == 0.0:
        assert k == pytest.approx(a, rel=1e-12)
    r = point.simple_shear(m, 100e3, 0.05, 400, 1e-3)
    assert r.stress_ratio[-1] == pytest.approx(k, rel=2e-3)


@pytest.mark.parametrize("softening", [0.0, 2.5e7])
def test_contracting_cone_step_bound_keeps_the_return_well_posed(softening):
    """A contracting cone (ψ = −15°, Λ < 0) compacts as it flows, which relaxes the mean stress
    and raises f: on a step longer than the bound η/Δt ≥ 2α(h_s + K|Λ|) the return's
    denominator αKΛ − α h_s + η/Δt can fall below zero and dγ comes out negative (an overstress
    of the wrong sign).  At the bound, dγ > 0 and the overstress f(σ, H) = η dγ/Δt > 0, in
    hydrostatic tension (apex) and in shear (cone)."""
    from fenicsgran.materials.ops import NUMPY

    m = constant_angle_material(psi_deg=-15.0, viscosity=1e5, softening=softening)
    a, L = m.alpha_const, m.Lambda_const
    assert L < 0.0
    dt_max = m.max_stable_dt()
    assert 0.5 * m.cfg.viscosity / dt_max == pytest.approx(a * (softening + m.K * -L), rel=1e-12)
    tension = 5e4 * np.eye(3)   # beyond the apex at H = 10 kPa
    shear = -1e5 * np.eye(3)
    shear[0, 1] = shear[1, 0] = 2e5
    for sigma_trial in (tension, shear):
        for dt, well_posed in ((dt_max, True), (1.0, False)):
            ret = m._return(sigma_trial, a, L, 0.0, m.cfg.viscosity / dt, NUMPY)
            dgamma = float(ret.dgamma)
            if well_posed:
                f = drucker_prager_yield(ret.sigma, a, m.adhesion(dgamma))
                assert dgamma > 0.0 and float(f) == pytest.approx(
                    m.cfg.viscosity * dgamma / dt, rel=1e-9)
            elif sigma_trial is tension:
                assert dgamma < 0.0   # what a step beyond the bound gives


def test_the_point_drivers_refuse_a_return_with_a_negative_multiplier():
    """Beyond the step bound the return above gives dγ < 0; the material-point drivers (which,
    unlike the FE step controller, take Δt from the caller) stop there instead of carrying on
    with a wrong-signed overstress.  At half the bound the same relaxation runs."""
    m = constant_angle_material(psi_deg=-20.0, viscosity=1e5, H=0.0)
    tension = 2e5 * np.eye(3)   # behind the apex: the return goes to the apex
    with pytest.raises(ValueError, match="dγ = .* < 0"):
        point.relaxation(m, tension, np.zeros((3, 3)), None, 1.0, 3)
    r = point.relaxation(m, tension, np.zeros((3, 3)), None, 0.5 * m.max_stable_dt(), 3)
    assert np.all(np.diff(r.gamma_p) > 0.0)


# --------------------------------------------------------------------------- 4. dilatancy
@pytest.mark.parametrize("psi", [5.0, 20.0, -20.0])
def test_dilatancy_rate_equals_Lambda(psi):
    """Flow rule (1.3): tr dε^p = Λ dγ.  At the triaxial plateau the elastic increments
    vanish, so the TOTAL strain increments obey it: tr dε/√(2 de:de) = Λ, and the
    lab dilatancy ratio dε_v/d(−ε_zz) = Λ/(1/√3 − Λ/3).  ψ < 0: a contracting cone, Λ < 0."""
    m = constant_angle_material(psi_deg=psi, viscosity=1e3)
    L = m.Lambda_const
    assert np.sign(L) == np.sign(psi)
    r = point.drained_triaxial(m, P0, -0.01, 50, RATE)
    d = r.strain[-1] - r.strain[-2]
    de = d - np.trace(d) / 3 * np.eye(3)
    assert np.trace(d) / math.sqrt(2 * np.sum(de * de)) == pytest.approx(L, rel=1e-8)
    dv = r.volume_strain[-1] - r.volume_strain[-2]
    da = r.axial_strain[-1] - r.axial_strain[-2]
    assert dv / da == pytest.approx(L / (1 / SQ3 - L / 3), rel=1e-8)
    # integrated: e_p = Λ γ^p (α, Λ constant), dilation positive
    assert np.trace(r.history["eps_p"]) == pytest.approx(L * r.gamma_p[-1], rel=1e-12)
    assert np.sign(r.volume_strain[-1]) == np.sign(psi)
