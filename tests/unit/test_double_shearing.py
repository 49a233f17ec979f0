"""Double-shearing law at a material point (fenicsgran.double_shearing) against
the seed's closed forms, the seed's own identities, and an independent
numerical bifurcation analysis.

Tolerances: the integrator runs with rtol = 1e-12 (DOP853); the path tests
ask for 1e-8 relative on stresses and 1e-8 deg on psi (measured errors are
~1e-10 or below).
"""

import numpy as np
import pytest

from fenicsgran import analytic
from fenicsgran import double_shearing as ds

PHI = 30.0
SPHI = np.sin(np.radians(PHI))
RTOL = 1e-8


def yield_stress(p, psi_deg, phi_deg=PHI, c=0.0):
    q = p * np.sin(np.radians(phi_deg)) + c * np.cos(np.radians(phi_deg))
    return np.array(ds.stress_from_invariants(p, q, psi_deg)), q


def random_traceless(rng):
    a, b, cc = rng.normal(size=3)
    return np.array([[a, b], [cc, -a]])


# --------------------------------------------------------------------------- the law
@pytest.mark.parametrize("seed", [0, 1, 2])
def test_law_satisfies_seed_identities(seed):
    """(2.36) reproduces (2.30) with lambda of (2.35), the double-shearing
    relation (2.20) with Omega of (2.22), and yield consistency qdot = pdot sin(phi)
    (2.33).  q != 1 so the printed 1/(q sin phi) of (2.36) would fail."""
    rng = np.random.default_rng(seed)
    phi = rng.uniform(15.0, 45.0)
    s = np.sin(np.radians(phi))
    sig, q = yield_stress(rng.uniform(50.0, 300.0), rng.uniform(-90.0, 90.0), phi,
                          c=rng.uniform(0, 20))
    L = random_traceless(rng)
    pdot = rng.normal() * 30.0
    J = ds.jaumann_rate_plane(sig, L, phi, pdot)
    sd = ds.material_rate(sig, L, J)
    sxx, szz, sxz = sig
    dxx, dzz, dxz = L[0, 0], L[1, 1], 0.5 * (L[0, 1] + L[1, 0])
    om = 0.5 * (L[0, 1] - L[1, 0])
    psi = 0.5 * np.arctan2(2 * sxz, sxx - szz)
    # (2.35) and (2.30)
    lam = (((dxx - dzz) * np.cos(2 * psi) + 2 * dxz * np.sin(2 * psi)) / (2 * q)
           + pdot * s * s / (2 * q**2))
    assert dxx == pytest.approx(0.5 * lam * (sxx - szz) - s / (4 * q) * (J[0] - J[1]), rel=1e-12,
                                abs=1e-12)
    assert dxz == pytest.approx(lam * sxz - s / (2 * q) * J[2], rel=1e-12, abs=1e-12)
    # (2.22), (2.20)
    Om = ((sxx - szz) * sd[2] - sxz * (sd[0] - sd[1])) / (4 * q**2)
    r220 = 2 * dxz * np.cos(2 * psi) - (dxx - dzz) * np.sin(2 * psi) + s * (2 * om + 2 * Om)
    assert abs(r220) < 1e-12 * np.abs(L).max()
    # (2.33): qdot from the rate equals pdot sin(phi); pdot from the rate equals pdot
    qdot = ((sxx - szz) * (J[0] - J[1]) + 4 * J[2] * sxz) / (4 * q)
    assert qdot == pytest.approx(pdot * s, rel=1e-12)
    assert -0.5 * (sd[0] + sd[1]) == pytest.approx(pdot, rel=1e-12)


@pytest.mark.parametrize("a", [0.37, 2.5, 1e3, -1.7])
def test_law_homogeneous_degree_one_and_objective(a):
    """F(sigma, a L, a pdot) = a F(sigma, L, pdot) (rate independence; the law
    is in fact linear), and a superposed spin leaves the Jaumann rate unchanged."""
    rng = np.random.default_rng(7)
    sig, _ = yield_stress(120.0, 23.0)
    L, pdot = random_traceless(rng), 4.0
    J = ds.jaumann_rate_plane(sig, L, PHI, pdot)
    np.testing.assert_allclose(ds.jaumann_rate_plane(sig, a * L, PHI, a * pdot), a * J, rtol=1e-13,
                               atol=1e-13 * abs(a) * np.abs(J).max())
    W0 = np.array([[0.0, 3.1], [-3.1, 0.0]])
    np.testing.assert_allclose(ds.jaumann_rate_plane(sig, L + W0, PHI, pdot), J, rtol=1e-13,
                               atol=1e-12)
    Ja = ds.jaumann_rate_axisymmetric(np.append(sig, 0.0), a * L, PHI, a * pdot)
    np.testing.assert_allclose(Ja, a * ds.jaumann_rate_axisymmetric(np.append(sig, 0.0), L, PHI,
                                                                     pdot),
                               rtol=1e-13, atol=1e-12 * abs(a))


def test_axisymmetric_law_is_5_19_and_5_11():
    """(5.19) written out (zz and rz lines as printed, rr with 4 q sin phi) and
    the double-shearing relation (5.11) with the spin of the principal axes."""
    rng = np.random.default_rng(3)
    sig, q = yield_stress(80.0, -17.0)
    srr, szz, srz = sig
    L = rng.normal(size=(2, 2))                 # not traceless: d_thth = -tr L
    pdot = 2.5
    J = ds.jaumann_rate_axisymmetric(np.append(sig, -80.0 + q), L, PHI, pdot)
    drr, dzz, drz = L[0, 0], L[1, 1], 0.5 * (L[0, 1] + L[1, 0])
    qdot = pdot * SPHI
    N = (drr - dzz) * (srr - szz) + 4 * drz * srz
    Jrr = (N / (4 * q * SPHI) + qdot / (2 * q)) * (srr - szz) - q / SPHI * (drr - dzz) - pdot
    Jzz = (N / (4 * q * SPHI) + qdot / (2 * q)) * (szz - srr) - q / SPHI * (dzz - drr) - pdot
    Jrz = (N / (2 * q * SPHI) + qdot / q) * srz - 2 * q / SPHI * drz
    np.testing.assert_allclose(J, [Jrr, Jzz, Jrz, qdot - pdot], rtol=1e-12)
    sd = ds.material_rate(sig, L, J)
    om = 0.5 * (L[0, 1] - L[1, 0])
    Om = ((srr - szz) * sd[2] - srz * (sd[0] - sd[1])) / (4 * q**2)
    psi = 0.5 * np.arctan2(2 * srz, srr - szz)
    r511 = 2 * drz * np.cos(2 * psi) - (drr - dzz) * np.sin(2 * psi) + SPHI * (2 * om + 2 * Om)
    assert abs(r511) < 1e-12


def test_bad_input():
    sig, _ = yield_stress(100.0, 10.0)
    with pytest.raises(ValueError, match="isochoric"):
        ds.jaumann_rate_plane(sig, np.eye(2), PHI)
    with pytest.raises(ValueError, match="phi_deg"):
        ds.jaumann_rate_plane(sig, np.zeros((2, 2)), 95.0)
    with pytest.raises(ValueError, match="yield surface"):
        ds.integrate_path(np.zeros((2, 2)), sig * 1.1 + 1.0, [0.0, 1.0], PHI)
    with pytest.raises(ValueError, match="hold"):
        ds.integrate_path(np.zeros((2, 2)), sig, [0.0, 1.0], PHI, hold="yy")


# --------------------------------------------------------------------------- §3 simple shear
@pytest.mark.parametrize("psi0, c", [(35.0, 0.0), (55.0, 5.0), (64.0, 0.0), (75.0, 12.0)])
def test_simple_shear_time_dependent(psi0, c):
    """(3.12) psi(t) and (3.13) shear stress under constant sigma_zz = -P.
    psi0 > psi_S = 60 deg crosses 90 deg; psi0 < psi_S falls towards -psi_S."""
    P, alpha = 100.0, 1.3
    t = np.linspace(0.0, 4.0, 81)
    r = ds.simple_shear(P, psi0, PHI, t, alpha=alpha, c=c)
    psi_ref = ds.simple_shear_psi_deg(t, psi0, PHI, alpha)
    np.testing.assert_allclose(r.psi_deg, psi_ref, rtol=0, atol=1e-8)
    far = np.abs(np.cos(np.radians(psi_ref))) > 0.05       # tan finite
    np.testing.assert_allclose(r.tan_psi[far], ds.simple_shear_tan_psi(t, psi0, PHI, alpha)[far],
                               rtol=RTOL)
    np.testing.assert_allclose(r.sigma_xz, ds.simple_shear_stress(psi_ref, P, PHI, c), rtol=0,
                               atol=RTOL * P)
    np.testing.assert_allclose(r.sigma_zz, -P, rtol=RTOL)
    np.testing.assert_allclose(r.yield_residual, 0.0, atol=RTOL * P)
    # the printed tan form of (3.13), where finite
    tp, ts = np.tan(np.radians(psi_ref[far])), np.tan(np.radians(60.0))
    s313 = 2 * (P * SPHI + c * np.cos(np.radians(PHI))) * tp / ((1 - SPHI) * (ts**2 + tp**2))
    np.testing.assert_allclose(r.sigma_xz[far], s313, rtol=RTOL)
    # shear stress falls monotonically as psi leaves psi_S (3.13)
    assert np.all(np.diff(r.sigma_xz) < 0)
    # and the whole path exceeds nothing: peak of (3.13) is the steady value (3.8)
    assert r.sigma_xz.max() < ds.simple_shear_steady_stress(P, PHI, c)[2]


def test_simple_shear_steady_and_unstable():
    """(3.7)-(3.8) steady state, the growth rate (3.11), rate independence."""
    P, alpha, c = 100.0, 0.8, 3.0
    psiS = ds.simple_shear_steady_psi_deg(PHI)
    assert psiS == pytest.approx(60.0)
    t = np.linspace(0.0, 3.0, 31)
    r = ds.simple_shear(P, psiS, PHI, t, alpha=alpha, c=c)
    ref = ds.simple_shear_steady_stress(P, PHI, c)
    for got, want in zip((r.sigma_xx, r.sigma_zz, r.sigma_xz), ref):
        np.testing.assert_allclose(got, want, rtol=1e-10)
    assert np.all(r.work_rate > 0)
    eps = 1e-7
    r = ds.simple_shear(P, psiS + np.degrees(eps), PHI, t, alpha=alpha, c=c)
    growth = np.radians(r.psi_deg - psiS) / eps
    np.testing.assert_allclose(growth, np.exp(ds.simple_shear_growth_rate(alpha, PHI) * t),
                               rtol=1e-4)
    # rate independence: alpha -> 3 alpha at t/3 gives the same path
    r1 = ds.simple_shear(P, 50.0, PHI, t, alpha=alpha)
    r3 = ds.simple_shear(P, 50.0, PHI, t / 3.0, alpha=3 * alpha)
    np.testing.assert_allclose(r3.sigma_xz, r1.sigma_xz, rtol=1e-10)
    np.testing.assert_allclose(r3.psi_deg, r1.psi_deg, rtol=1e-10)


# --------------------------------------------------------------------------- §4 pure shear
@pytest.mark.parametrize("psi0, c", [(3.0, 0.0), (-8.0, 7.0), (20.0, 0.0)])
def test_pure_shear_time_dependent(psi0, c):
    """(4.8) tan psi(t); Z(t) of (4.9) (derived form), its limit (4.10); the
    printed (4.9) is 2q for c = 0; Z(0) is (4.5)."""
    X, e = 100.0, 0.6
    t = np.linspace(0.0, 6.0, 61)
    r = ds.pure_shear(X, psi0, PHI, t, e=e, c=c)
    tan_ref = ds.pure_shear_tan_psi(t, psi0, PHI, e)
    psi_ref = np.degrees(np.arctan(tan_ref))
    np.testing.assert_allclose(r.psi_deg, psi_ref, rtol=0, atol=1e-8)
    mod = np.abs(psi_ref) < 80.0
    np.testing.assert_allclose(r.tan_psi[mod], tan_ref[mod], rtol=RTOL)
    np.testing.assert_allclose(r.Z, ds.pure_shear_Z(psi_ref, X, PHI, c), rtol=RTOL)
    np.testing.assert_allclose(r.sigma_xx, -X, rtol=RTOL)
    np.testing.assert_allclose(r.q, ds.pure_shear_q(psi_ref, X, PHI, c), rtol=RTOL)
    if c == 0.0:   # the seed's printed right-hand side of (4.9) is the stress difference 2q
        printed = 2 * X * SPHI * (1 + tan_ref**2) / ((1 - SPHI) + (1 + SPHI) * tan_ref**2)
        np.testing.assert_allclose(2 * r.q, printed, rtol=RTOL)
    assert ds.pure_shear_Z(0.0, X, PHI, c) == pytest.approx(ds.pure_shear_steady_Z(X, PHI, c),
                                                            rel=1e-14)
    assert np.all(np.diff(r.Z) < 0)
    assert r.Z[-1] == pytest.approx(ds.pure_shear_Z_limit(X, PHI, c), rel=1e-8)


def test_pure_shear_steady_and_unstable():
    """(4.3)-(4.5) steady state and the growth rate (4.7)."""
    X, e = 50.0, 1.0
    t = np.linspace(0.0, 2.0, 21)
    r = ds.pure_shear(X, 0.0, PHI, t, e=e)
    np.testing.assert_allclose(r.Z, ds.pure_shear_steady_Z(X, PHI), rtol=1e-12)
    assert ds.pure_shear_steady_Z(X, PHI) == pytest.approx(3 * X)   # (1 + 1/2)/(1 - 1/2)
    eps = 1e-6
    r = ds.pure_shear(X, np.degrees(eps), PHI, t, e=e)
    np.testing.assert_allclose(np.radians(r.psi_deg) / eps,
                               np.exp(ds.pure_shear_growth_rate(e, PHI) * t), rtol=1e-4)


# -------------------------------------------------------------------------- §6 cylinder compression
@pytest.mark.parametrize("psi0, c", [(4.0, 0.0), (-10.0, 6.0)])
def test_cylinder_compression(psi0, c):
    """(6.6) with cosec phi in the exponent, Z(t) of (6.7) (derived form), (6.5)
    at psi0 = 0, e -> 3k/4 equivalence with pure shear, Haar-von Karman sigma_thth."""
    R, k = 100.0, 0.8
    t = np.linspace(0.0, 5.0, 51)
    r = ds.cylinder_compression(R, psi0, PHI, t, k=k, c=c)
    tan_ref = ds.cylinder_tan_psi(t, psi0, PHI, k)
    np.testing.assert_allclose(tan_ref, np.tan(np.radians(psi0)) * np.exp(1.5 * k * t / SPHI),
                               rtol=1e-14)
    psi_ref = np.degrees(np.arctan(tan_ref))
    np.testing.assert_allclose(r.psi_deg, psi_ref, rtol=0, atol=1e-8)
    np.testing.assert_allclose(r.Z, ds.cylinder_Z(psi_ref, R, PHI, c), rtol=RTOL)
    np.testing.assert_allclose(r.sigma_xx, -R, rtol=RTOL)
    np.testing.assert_allclose(r.sigma_thth, -r.p + r.q, rtol=1e-14)
    # sigma_thth is the major principal stress sigma_I (5.4), equal to the in-plane major
    assert np.all(r.sigma_thth >= np.maximum(r.sigma_xx, r.sigma_zz) - 1e-9 * R)
    assert r.Z[-1] == pytest.approx(ds.cylinder_Z_limit(R, PHI, c), rel=1e-6)
    ps = ds.pure_shear(R, psi0, PHI, t, e=0.75 * k, c=c)
    np.testing.assert_allclose(r.psi_deg, ps.psi_deg, rtol=0, atol=1e-9)
    np.testing.assert_allclose(r.Z, ps.Z, rtol=1e-10)
    r0 = ds.cylinder_compression(R, 0.0, PHI, t[:5], k=k, c=c)
    np.testing.assert_allclose(r0.Z, ds.cylinder_steady_Z(R, PHI, c), rtol=1e-12)
    np.testing.assert_allclose(r0.sigma_thth, -R, rtol=1e-12)      # (6.3)


# --------------------------------------------------------------------------- bands
def test_band_normals_simple_shear_and_pure_shear():
    """(3.29) at psi_S gives delta = 90 deg (shear planes) and phi; at psi = 0
    (4.11) gives +-(45 - phi/2): band lines at +-(45 + phi/2) to the major
    (least compressive) principal direction x."""
    for phi in (20.0, 30.0, 37.0):
        dp, dm = ds.band_normal_angles(ds.simple_shear_steady_psi_deg(phi), phi)
        assert (dp, dm) == (pytest.approx(90.0), pytest.approx(phi))
        dp, dm = ds.band_normal_angles(0.0, phi)
        assert (dp, dm) == (pytest.approx(45.0 - phi / 2), pytest.approx(-(45.0 - phi / 2)))
        lp, lm = ds.band_line_angles(0.0, phi)
        assert (lp, lm) == (pytest.approx(135.0 - phi / 2), pytest.approx(45.0 + phi / 2))
        assert ds.plane_band_inclination(phi) == pytest.approx(45.0 + phi / 2)
        assert ds.plane_band_inclination(phi) == pytest.approx(
            float(analytic.coulomb_inclination(phi)))


def test_band_lines_are_critical_surfaces():
    """Bands lie on the surfaces (2.9) where the critical shear stress is
    mobilized, and make 45 + phi/2 with the least compressive direction psi."""
    rng = np.random.default_rng(11)
    psi, phi = rng.uniform(-90, 90, 50), rng.uniform(5, 50, 50)
    lines = np.sort(np.column_stack(ds.band_line_angles(psi, phi)), axis=1)
    crit = np.sort(np.column_stack(ds.critical_surface_angles(psi, phi)), axis=1)
    np.testing.assert_allclose(lines, crit, atol=1e-12)
    for ang in ds.band_line_angles(psi, phi):
        rel = np.mod(ang - psi, 180.0)
        acute = np.minimum(rel, 180.0 - rel)
        np.testing.assert_allclose(acute, 45.0 + phi / 2, atol=1e-12)
    # (2.8): the critical surfaces (2.9) maximize |tau| - sigma_n tan(phi) over
    # the surface direction gamma (sigma_n the compressive normal traction)
    g = np.linspace(0.0, 180.0, 180000, endpoint=False)
    for k in range(5):
        pk, tk = 1.0, np.radians(phi[k])
        qk = pk * np.sin(tk)
        a2 = 2 * np.radians(g - psi[k])
        # (2.6) gives the compressive normal traction p + q cos 2(gamma - psi)
        # (printed in (2.7) as -p + q cos ...; (2.8) uses the correct one)
        mob = qk * np.abs(np.sin(a2)) - (pk + qk * np.cos(a2)) * np.tan(tk)
        # (2.6), tension +
        sig_n = ((-pk + qk * np.cos(2 * np.radians(psi[k]))) * np.sin(np.radians(g)) ** 2
                 - 2 * qk * np.sin(2 * np.radians(psi[k])) * np.sin(np.radians(g))
                 * np.cos(np.radians(g))
                 + (-pk - qk * np.cos(2 * np.radians(psi[k]))) * np.cos(np.radians(g)) ** 2)
        np.testing.assert_allclose(-sig_n, pk + qk * np.cos(a2), atol=1e-12)
        is_max = (mob > np.roll(mob, 1)) & (mob >= np.roll(mob, -1))
        best = np.sort(g[is_max])
        assert len(best) == 2
        np.testing.assert_allclose(mob[is_max], 0.0, atol=1e-9)      # q = p sin(phi): critical
        want = np.sort(ds.critical_surface_angles(psi[k], phi[k]))
        assert np.all(np.abs(np.mod(best - want + 90, 180) - 90) < 2e-3)


@pytest.mark.parametrize("psi, phi", [(60.0, 30.0), (0.0, 30.0), (-33.0, 22.0), (71.0, 41.0)])
def test_bifurcation_determinant_vanishes_on_3_29(psi, phi):
    """Independent check of (3.29): the 2x2 band system built from the law
    (jumps in the tangential velocity gradient and in pdot, equilibrium
    across the band) is singular exactly at delta = psi +- (45 - phi/2)."""
    sig, q = yield_stress(140.0, psi, phi)
    s = np.sin(np.radians(phi))
    deltas = np.linspace(-90.0, 90.0, 3600, endpoint=False)   # one period of n
    det = np.array([ds.bifurcation_determinant(sig, d, phi) for d in deltas])
    closed = -(q / s) * (s - np.cos(2 * np.radians(psi - deltas))) ** 2
    np.testing.assert_allclose(det, closed, rtol=0, atol=1e-10 * np.abs(closed).max())
    for d in ds.band_normal_angles(psi, phi):
        assert abs(ds.bifurcation_determinant(sig, d, phi)) < 1e-12 * np.abs(det).max()
    # the two zeros of the scan (local minima of |det|) sit on (3.29), mod 180
    a = np.abs(det)
    mins = deltas[(a <= np.roll(a, 1)) & (a <= np.roll(a, -1)) & (a < 1e-3 * a.max())]
    want = np.array(ds.band_normal_angles(psi, phi))
    for m in mins:
        assert np.min(np.abs(np.mod(m - want + 90.0, 180.0) - 90.0)) <= 0.05
    assert len(mins) == 2


def test_conical_band_semi_angle():
    """(6.14): normals at +-(45 - phi/2) to r at psi~ = 0: a cone of vertex
    semi-angle 45 - phi/2 about z, whose walls make 45 + phi/2 with r (the
    least compressive direction) - the critical surfaces (5.9)."""
    for phi in (25.0, 30.0, 40.0):
        semi = ds.conical_band_semi_angle(phi)
        assert semi == pytest.approx(45.0 - phi / 2)
        dp, dm = ds.conical_band_normal_angles(0.0, phi)
        assert (dp, dm) == (pytest.approx(semi), pytest.approx(-semi))
        wall = np.sort(ds.band_line_angles(0.0, phi))          # wall directions to r
        assert np.min(np.abs(wall - 90.0)) == pytest.approx(semi)   # angle to the z axis
        assert np.sort(ds.critical_surface_angles(0.0, phi)) == pytest.approx(wall)
        assert semi + ds.plane_band_inclination(phi) == pytest.approx(90.0)
