"""Closed forms of fenicsgran.analytic_hencky (seed finite-strains-granular-hencky-cone)
against independent numerics: numpy eigen-decompositions of l = F F^T, scipy
minimisation over the cone, finite differences of the potential, sympy, and a
direct solution of the equilibrium/constitutive equations of sec. 5."""

import numpy as np
import pytest
from scipy.integrate import quad, solve_ivp
from scipy.optimize import minimize

from fenicsgran import analytic_hencky as ah

I3 = np.eye(3)
RNG_SEED = 12345

# Fig. 6 material: friction0 = 0.5, kappa_* = 1.25, n = 0.5
FR0, KS, N = 0.5, 1.25, 0.5


def rand_sym(rng, scale=1.0):
    a = rng.normal(size=(3, 3)) * scale
    return 0.5 * (a + a.T)


def dev(a):
    return a - np.trace(a) / 3 * I3


def nu_at(stretch, fr0=FR0, ks=KS, n=N):
    return float(ah.nu_of_friction(ah.friction_of_stretch(stretch, fr0, ks, n)))


# =========================================================================== sec. 1
def test_nu_of_friction_values_and_range():
    assert ah.nu_of_friction(0.5) == pytest.approx(np.sqrt(8.0 / 3.0))
    assert ah.friction_of_nu(ah.nu_of_friction(0.3)) == pytest.approx(0.3)
    assert ah.nu_bar_of_nu(ah.nu_of_friction(0.5)) == pytest.approx(np.sqrt(4 - 1 / 3))
    with pytest.raises(ValueError):
        ah.nu_of_friction(np.sqrt(3) / 2)
    with pytest.raises(ValueError):
        ah.nu_of_friction(0.9)
    assert np.isinf(ah.nu_of_friction(0.0))


def test_friction_law_derivative_and_f_factor():
    rho0, rho_star = 1600.0, 1600.0 / KS
    assert ah.friction_of_density(rho0, FR0, rho0, rho_star, N) == pytest.approx(FR0)
    assert ah.friction_of_density(rho_star * 0.99, FR0, rho0, rho_star, N) == 0.0
    assert ah.friction_of_density(rho_star, FR0, rho0, rho_star, N) == 0.0
    for rho in [1300.0, 1400.0, 1500.0, 1600.0, 1650.0]:
        d = 1e-6 * rho
        fd = (ah.friction_of_density(rho + d, FR0, rho0, rho_star, N)
              - ah.friction_of_density(rho - d, FR0, rho0, rho_star, N)) / (2 * d)
        an = ah.dfriction_drho(rho, FR0, rho0, rho_star, N)
        assert an == pytest.approx(fd, rel=1e-6)
        fr = ah.friction_of_density(rho, FR0, rho0, rho_star, N)
        # general definition after (2.7) == power-law form of sec. 3
        assert ah.f_factor_general(rho, fr, fd, rho0) == pytest.approx(
            ah.f_factor(rho, FR0, rho0, rho_star, N), rel=1e-6)
        # stretch forms with rho = rho0/k
        k = rho0 / rho
        assert ah.friction_of_stretch(k, FR0, KS, N) == pytest.approx(fr, rel=1e-12)
        assert ah.f_of_stretch(k, KS, N) == pytest.approx(ah.f_factor(rho, FR0, rho0, rho_star, N))
    assert ah.f_factor(rho0, FR0, rho0, rho_star, N) == pytest.approx(1.0)
    assert ah.f_factor(1400.0, FR0, rho0, rho_star, N) > 1.0     # dilated
    assert np.isinf(ah.f_factor(rho_star, FR0, rho0, rho_star, N))


def test_dnu_dstretch_and_dnubar_dstretch():
    for k in [1.0, 1.05, 1.15, 1.22]:
        d = 1e-6
        def nu(x):
            return nu_at(x)

        def nub(x):
            return float(ah.nu_bar_of_nu(nu_at(x)))

        an = ah.dnu_dstretch(k, FR0, KS, N)
        assert an == pytest.approx((nu(k + d) - nu(k - d)) / (2 * d), rel=1e-6)
        # printed "nu' = n/(kappa^2 nu (k* - k))" also holds for nu_bar with nu -> nu_bar
        fr = float(ah.friction_of_stretch(k, FR0, KS, N))
        an_bar = N / (fr**2 * nub(k) * (KS - k))
        assert an_bar == pytest.approx((nub(k + d) - nub(k - d)) / (2 * d), rel=1e-6)


@pytest.mark.parametrize("k, variable", [(k, v) for k in [1.001, 1.02, 1.1, 1.2, 1.24]
                                          for v in (False, True)] + [(1.6, False), (3.0, False)])
def test_dilatancy_curve_is_cone_boundary(k, variable):
    """(1.7) <=> friction gamma(h) = theta(h), with h from numpy eigh of l = F F^T
    (constant friction0, or friction(rho0/k) by (1.8) for k < k*)."""
    if variable:
        fr = float(ah.friction_of_stretch(k, FR0, KS, N))
    else:
        fr = FR0
    nu = float(ah.nu_of_friction(fr))
    chi = ah.dilatancy_shear(k, nu)
    F = ah.uniform_shear_deformation_gradient(chi, k)
    h = ah.hencky_strain(F)
    th, ga = ah.volume_strain(h), ah.shear_intensity_strain(h)
    assert th == pytest.approx(np.log(k), rel=1e-12)
    assert fr * ga == pytest.approx(th, rel=1e-10)
    eig = np.linalg.eigvalsh(F @ F.T)
    assert np.min(abs(eig - k**nu)) < 1e-10 * k**nu            # l1 = k^nu
    assert np.min(abs(eig - k**-nu)) < 1e-10                   # l2 = k^-nu
    assert np.min(abs(eig - k**2)) < 1e-10 * k**2              # l3 = k^2
    # a 1 % error in chi leaves the cone boundary: the check can fail
    h_bad = ah.hencky_strain(ah.uniform_shear_deformation_gradient(1.01 * chi, k))
    assert abs(fr * ah.shear_intensity_strain(h_bad) - th) > 1e-4 * th
    # the closed-form Hencky tensor (3.1)
    np.testing.assert_allclose(ah.uniform_shear_hencky(k, nu), h, atol=1e-12)


def test_dilatancy_small_strain_tangent():
    nu = ah.nu_of_friction(0.4)
    for d in [1e-3, 1e-4]:
        assert ah.dilatancy_shear(1 + d, nu) == pytest.approx(nu * d, rel=2 * d)


def test_dilatancy_formulas_symbolically():
    sp = pytest.importorskip("sympy")
    k, nu, chi = sp.symbols("k nu chi", positive=True)
    l = sp.Matrix([[1, chi, 0], [chi, 1 + chi**2, 0], [0, 0, k**2]])
    F = sp.Matrix([[1, 0, 0], [chi, 1, 0], [0, 0, k]])
    assert sp.simplify(F * F.T - l) == sp.zeros(3, 3)
    # (1.7): l1 + l2 = trace of the 2x2 block with l1 = k^nu, l2 = k^-nu
    c = k ** (nu / 2) - k ** (-nu / 2)
    assert sp.simplify(k**nu + k**-nu - (2 + c**2)) == 0
    # (5.2): k^2 chi^2 = l1 + l2 - 1 - k^2 with l1 = k^(1+nb), l2 = k^(1-nb)
    nb = sp.symbols("nb", positive=True)
    chi52 = sp.sqrt((k ** (nb - 1) - 1) * (1 - k ** (-nb - 1)))
    assert sp.simplify(sp.expand(k**2 * chi52**2 - (k ** (1 + nb) + k ** (1 - nb) - 1 - k**2))) == 0


# =========================================================================== sec. 2: projection
K_MOD, MU_MOD = 7.0, 3.0


def _samples(rng, fr, count=40):
    """Random tensors, forced to cover the three regimes."""
    out = []
    for i in range(count):
        s = rand_sym(rng)
        if i % 3 == 0:   # well inside K
            s = dev(s) - 3.0 * I3 * (1 + np.sqrt(0.5 * np.sum(dev(s) ** 2)) / fr)
        elif i % 3 == 1:  # apex: tension with mu p + friction k tau < 0
            tau = np.sqrt(0.5 * np.sum(dev(s) ** 2))
            s = dev(s) + (2.0 * fr * K_MOD * tau / MU_MOD + 0.1) * I3
        out.append(s)
    return out


def test_cone_projection_regimes_idempotent_orthogonal():
    rng = np.random.default_rng(RNG_SEED)
    fr = 0.45
    seen = set()
    for s in _samples(rng, fr):
        sp_ = ah.cone_projection(s, fr, K_MOD, MU_MOD)
        seen.add(ah.cone_regime(s, fr, K_MOD, MU_MOD))
        # in K
        assert ah.shear_intensity(sp_) <= fr * ah.pressure(sp_) + 1e-12
        # idempotent
        np.testing.assert_allclose(ah.cone_projection(sp_, fr, K_MOD, MU_MOD), sp_, atol=1e-12)
        # (s^pi, s - s^pi) = 0 and (s~, s - s^pi) <= 0 for s~ in K
        r = s - sp_
        assert abs(ah.energy_inner(r, sp_, K_MOD, MU_MOD)) < 1e-12
        for _ in range(5):
            d = dev(rand_sym(rng))
            pt = abs(rng.normal()) + 0.1
            st = -pt * I3 + d * (fr * pt * rng.uniform() / ah.shear_intensity(d))
            assert ah.energy_inner(r, st, K_MOD, MU_MOD) <= 1e-12
    assert seen == {"inside", "apex", "surface"}


def test_energy_inner_matches_hooke_form():
    rng = np.random.default_rng(1)
    rho0 = 2.0
    h, ht = rand_sym(rng), rand_sym(rng)
    s, st = ah.hooke_s(h, K_MOD, MU_MOD, rho0), ah.hooke_s(ht, K_MOD, MU_MOD, rho0)
    # (s~, s) = s~ : h/rho0 = s : h~/rho0
    assert ah.energy_inner(st, s, K_MOD, MU_MOD) == pytest.approx(np.sum(st * h) / rho0)
    assert ah.energy_inner(st, s, K_MOD, MU_MOD) == pytest.approx(np.sum(s * ht) / rho0)
    assert ah.pressure(s) == pytest.approx(-K_MOD * np.trace(h) / rho0)
    assert ah.shear_intensity(s) == pytest.approx(MU_MOD * ah.shear_intensity_strain(h) / rho0)


def _dev_basis():
    b = []

    def E(i, j):
        return np.outer(I3[i], I3[j])

    b.append((E(0, 0) - E(1, 1)) / np.sqrt(2))
    b.append((E(0, 0) + E(1, 1) - 2 * E(2, 2)) / np.sqrt(6))
    for i, j in [(0, 1), (0, 2), (1, 2)]:
        b.append((E(i, j) + E(j, i)) / np.sqrt(2))
    return b


def test_cone_projection_is_the_energy_minimiser():
    """Compare with SLSQP over s~ = -p I + sum d_a B_a, p >= 0, tau <= friction p."""
    rng = np.random.default_rng(7)
    B = _dev_basis()
    fr = 0.4
    for s in _samples(rng, fr, count=12):
        def tens(x):
            return -x[0] * I3 + sum(xa * Ba for xa, Ba in zip(x[1:], B))

        def dist2(x):
            d = s - tens(x)
            return ah.energy_inner(d, d, K_MOD, MU_MOD)

        cons = [{"type": "ineq", "fun": lambda x: fr**2 * x[0] ** 2 - 0.5 * np.sum(x[1:] ** 2)},
                {"type": "ineq", "fun": lambda x: x[0]}]
        best = np.inf
        for x0 in [np.r_[1.0, np.zeros(5)],
                   np.r_[abs(ah.pressure(s)) + 0.5, 0.1 * rng.normal(size=5)]]:
            res = minimize(dist2, x0, method="SLSQP", constraints=cons,
                           options={"ftol": 1e-14, "maxiter": 500})
            x = res.x.copy()
            x[0] = max(x[0], 0.0)                       # make SLSQP's answer strictly feasible
            tau = np.sqrt(0.5 * np.sum(x[1:] ** 2))
            if tau > fr * x[0]:
                x[1:] *= fr * x[0] / tau
            if dist2(x) < best:
                best, xb = dist2(x), x
        sp_ = ah.cone_projection(s, fr, K_MOD, MU_MOD)
        d = s - sp_
        ours = ah.energy_inner(d, d, K_MOD, MU_MOD)
        assert ours <= best + 1e-12
        assert ours == pytest.approx(best, rel=1e-5, abs=1e-9)
        np.testing.assert_allclose(tens(xb), sp_, atol=2e-4)


def test_cone_projection_continuous_across_regime_boundaries():
    fr = 0.5
    d = dev(np.array([[1.0, 0.3, 0.0], [0.3, -0.4, 0.2], [0.0, 0.2, -0.6]]))
    t0 = ah.shear_intensity(d)
    for eps in [1e-6, 1e-8]:
        # inside/surface boundary: tau = friction p
        p = t0 / fr
        a = ah.cone_projection(-p * (1 + eps) * I3 + d, fr, K_MOD, MU_MOD)
        b = ah.cone_projection(-p * (1 - eps) * I3 + d, fr, K_MOD, MU_MOD)
        assert np.max(abs(a - b)) < 10 * eps
        # apex/surface boundary: mu p + friction k tau = 0
        p = -fr * K_MOD * t0 / MU_MOD
        a = ah.cone_projection(-p * (1 + eps) * I3 + d, fr, K_MOD, MU_MOD)
        b = ah.cone_projection(-p * (1 - eps) * I3 + d, fr, K_MOD, MU_MOD)
        assert np.max(abs(a)) < 10 * eps and np.max(abs(b)) < 10 * eps


def test_potential_piecewise_equals_projection_norm_and_gradient():
    """2 rho0 Phi (after (2.4)) = rho0^2 |s^pi|^2, and dPhi/dh = s^pi (finite differences)."""
    rng = np.random.default_rng(3)
    rho0, fr = 1.7, 0.45
    seen = set()
    for i in range(30):
        h = rand_sym(rng, 0.1)
        s = ah.hooke_s(h, K_MOD, MU_MOD, rho0)
        seen.add(ah.cone_regime(s, fr, K_MOD, MU_MOD))
        sp_ = ah.cone_projection(s, fr, K_MOD, MU_MOD)
        val = ah.two_rho0_phi(h, fr, K_MOD, MU_MOD)
        assert val == pytest.approx(rho0**2 * ah.energy_inner(sp_, sp_, K_MOD, MU_MOD), rel=1e-12,
                                    abs=1e-15)
        E = rand_sym(rng)
        step = 1e-6
        dphi = (ah.two_rho0_phi(h + step * E, fr, K_MOD, MU_MOD)
                - ah.two_rho0_phi(h - step * E, fr, K_MOD, MU_MOD)) / (2 * step) / (2 * rho0)
        assert dphi == pytest.approx(np.sum(sp_ * E), rel=1e-6, abs=1e-9)
    assert seen == {"inside", "apex", "surface"}


def _phi_variable(h, k, mu, rho0, fr0, rho_star, n):
    rho = rho0 * np.exp(-np.trace(h))
    fr = float(ah.friction_of_density(rho, fr0, rho0, rho_star, n))
    return ah.two_rho0_phi(h, fr, k, mu) / (2 * rho0)


def test_corrective_pressure_from_derivative_of_potential():
    """sigma^c = rho dPhi/dh with friction = friction(rho(h)) equals rho s^pi - q delta,
    q with the factor rho/rho0 (absent from the printed (2.5))."""
    rng = np.random.default_rng(11)
    k, mu, rho0 = 9.0, 4.0, 2.0
    rho_star = rho0 / KS
    checked = 0
    while checked < 8:
        th = rng.uniform(0.02, 0.18)          # dilated, rho > rho_*
        rho = rho0 * np.exp(-th)
        fr = float(ah.friction_of_density(rho, FR0, rho0, rho_star, N))
        d = dev(rand_sym(rng))
        ga_target = (th / fr) * rng.uniform(1.05, 2.0)
        d *= ga_target / ah.shear_intensity_strain(d)
        h = d + th / 3 * I3
        if ah.cone_regime(ah.hooke_s(h, k, mu, rho0), fr, k, mu) != "surface":
            continue
        sig = ah.quasi_static_stress(h, k, mu, rho0, FR0, rho_star, N)
        q = ah.corrective_pressure(h, k, mu, rho0, FR0, rho_star, N)
        assert q > 0
        for _ in range(3):
            E = rand_sym(rng)
            step = 1e-6
            fd = rho * (_phi_variable(h + step * E, k, mu, rho0, FR0, rho_star, N)
                        - _phi_variable(h - step * E, k, mu, rho0, FR0, rho_star, N)) / (2 * step)
            assert np.sum(sig * E) == pytest.approx(fd, rel=1e-6, abs=1e-10)
        # the printed q (without rho/rho0) does not match: the check can fail
        sig_printed = sig - (rho0 / rho - 1.0) * q * I3
        E = I3
        fd = rho * (_phi_variable(h + 1e-6 * E, k, mu, rho0, FR0, rho_star, N)
                    - _phi_variable(h - 1e-6 * E, k, mu, rho0, FR0, rho_star, N)) / 2e-6
        assert abs(np.sum(sig_printed * E) - fd) > 1e-4 * abs(fd)
        # (2.6): tau(sigma^c) = friction (p(sigma^c) - q)
        assert ah.shear_intensity(sig) == pytest.approx(fr * (ah.pressure(sig) - q), rel=1e-10)
        checked += 1


def test_corrective_pressure_rigid_limit_gives_f():
    """On the dilatancy surface (k, mu arbitrary): q -> (f-1) p/f, tau -> friction p/f (2.8)."""
    rho0 = 1.0
    for stretch in [1.02, 1.1, 1.2]:
        nu = nu_at(stretch)
        h = ah.hencky_strain(ah.uniform_shear_deformation_gradient(ah.dilatancy_shear(stretch, nu),
                                                                   stretch))
        f = float(ah.f_of_stretch(stretch, KS, N))
        fr = float(ah.friction_of_stretch(stretch, FR0, KS, N))
        for k, mu in [(10.0, 3.0), (1e3, 1e2)]:
            hh = h - 1e-8 * I3
            sig = ah.quasi_static_stress(hh, k, mu, rho0, FR0, rho0 / KS, N)
            q = ah.corrective_pressure(hh, k, mu, rho0, FR0, rho0 / KS, N)
            p = ah.pressure(sig)
            assert q == pytest.approx((f - 1) / f * p, rel=1e-5)
            assert ah.shear_intensity(sig) == pytest.approx(fr * p / f, rel=1e-5)
            np.testing.assert_allclose(sig / p, ah.rigid_limit_stress_ratio(h, fr, f), atol=1e-5)


# =========================================================================== sec. 3
@pytest.mark.parametrize("ks", [KS, None])
def test_uniform_shear_onset_limit(ks):
    p0 = 2.5e4
    st = ah.uniform_shear_stresses(1.0 + 1e-12, p0, FR0, ks, N)
    s11, s22, s33, s12 = ah.uniform_shear_onset(p0, FR0)
    nu0 = ah.nu_of_friction(FR0)
    assert s11 == pytest.approx(-p0 * (1 + 2 / nu0**2)) and s12 == pytest.approx(p0 / nu0)
    for key, ref in [("s11", s11), ("s22", s22), ("s33", s33), ("s12", s12)]:
        assert st[key] == pytest.approx(ref, rel=1e-9)
    # the onset state lies on the cone K (f = 1)
    sig = np.array([[s11, s12, 0], [s12, s22, 0], [0, 0, s33]])
    assert ah.shear_intensity(sig) == pytest.approx(FR0 * ah.pressure(sig))


@pytest.mark.parametrize("ks", [KS, None])
@pytest.mark.parametrize("stretch", [1.0005, 1.03, 1.1, 1.18, 1.23])
@pytest.mark.parametrize("s33v", [0.0, 300.0])
def test_uniform_shear_stresses_against_numerical_projection(stretch, ks, s33v):
    """(3.3) vs: h by eigh from (1.2)+(1.7); sigma^c from the elastic cone projection and q
    of (2.5) just past the dilatancy surface (rigid limit); scaled so sigma33 = -p0."""
    p0, rho0 = 1.0e4, 1.0
    rho_star = rho0 / ks if ks else 0.0   # rho_* = 0: constant friction
    nu = nu_at(stretch, FR0, ks, N)
    h = ah.hencky_strain(ah.uniform_shear_deformation_gradient(ah.dilatancy_shear(stretch, nu),
                                                               stretch))
    sig = ah.quasi_static_stress(h - 1e-9 * I3, 50.0, 20.0, rho0, FR0, rho_star, N)
    sig = sig / ah.pressure(sig)
    sig = sig * (-(p0 + s33v) / sig[2, 2])          # sigma33^c + sigma33^v = -p0
    st = ah.uniform_shear_stresses(stretch, p0, FR0, ks, N, sigma33_v=s33v)
    for key, (i, j) in [("s11", (0, 0)), ("s22", (1, 1)), ("s33", (2, 2)), ("s12", (0, 1))]:
        assert st[key] == pytest.approx(sig[i, j], rel=1e-5, abs=1e-6 * p0)
    assert st["p"] == pytest.approx(ah.pressure(sig), rel=1e-5)
    assert (sig[0, 2] == pytest.approx(0, abs=1e-9 * p0)
            and sig[1, 2] == pytest.approx(0, abs=1e-9 * p0))


def test_uniform_shear_relaxes_to_viscous_state():
    """As k -> k*, the deviator of sigma^c relaxes; normal stresses -> -p0 (Fig. 4)."""
    p0 = 1.0
    st = ah.uniform_shear_stresses(np.array([1.0, 1.1, 1.2, 1.249, 1.25]), p0, FR0, KS, N)
    assert np.all(np.diff(st["s12"]) < 0) and st["s12"][-1] == 0.0
    np.testing.assert_allclose([st["s11"][-1], st["s22"][-1]], -p0, rtol=1e-12)
    assert abs(st["s11"][-2] + p0) < 0.05 * p0


# =========================================================================== sec. 4
def test_couette_flow_solution():
    r0, omega0, eta, p0 = 0.05, 2.0, 40.0, 500.0
    c = ah.couette_flow(r0, omega0, eta, p0, FR0)
    r1, A, nu0 = c["r1"], c["A"], c["nu0"]
    assert ah.couette_omega(r0, r0, r1, omega0) == pytest.approx(omega0)
    assert ah.couette_omega(r1, r0, r1, omega0) == pytest.approx(0.0, abs=1e-14)
    # sigma_rphi = eta r domega/dr, and equilibrium d sigma/dr + 2 sigma/r = 0
    for r in np.linspace(r0 * 1.01, r1 * 0.99, 5):
        d = 1e-7
        dw = (ah.couette_omega(r + d, r0, r1, omega0)
              - ah.couette_omega(r - d, r0, r1, omega0)) / (2 * d)
        s = ah.couette_shear_stress(r, r0, r1, omega0, eta)
        assert s == pytest.approx(eta * r * dw, rel=1e-6)
        ds = (ah.couette_shear_stress(r + d, r0, r1, omega0, eta)
              - ah.couette_shear_stress(r - d, r0, r1, omega0, eta)) / (2 * d)
        assert ds + 2 * s / r == pytest.approx(0.0, abs=1e-6 * abs(s) / r)
    # interface: limit state (3.4) (|sigma_rphi| = p0/nu0, sigma_r = -p1)
    s1 = ah.couette_shear_stress(r1, r0, r1, omega0, eta)
    assert -s1 == pytest.approx(p0 / nu0)
    assert c["p1"] == pytest.approx(-ah.uniform_shear_onset(p0, FR0)[0])
    # dead zone r >= r1: sigma_r = sigma_phi = -p1, sigma_z = -p0, inside K (on it at r1)
    for r, on in [(r1, True), (1.5 * r1, False), (5 * r1, False)]:
        t = ah.couette_shear_stress(r, r0, r1, omega0, eta)
        sig = np.array([[-c["p1"], t, 0], [t, -c["p1"], 0], [0, 0, -p0]])
        tau, p = ah.shear_intensity(sig), ah.pressure(sig)
        if on:
            assert tau == pytest.approx(FR0 * p)
        else:
            assert tau < FR0 * p
    # torque, threshold, inverse relations (4.4)
    assert c["M0"] == pytest.approx(
        -2 * np.pi * r0**2 * ah.couette_shear_stress(r0, r0, r1, omega0, eta))
    assert c["M0"] == pytest.approx(4 * np.pi * eta * A * r1**2)
    assert c["M0"] > c["M0_star"]
    nu0_b, eta_b = ah.couette_inverse(c["M0"], r0, r1, omega0, p0)
    assert nu0_b == pytest.approx(nu0) and eta_b == pytest.approx(eta)
    assert 1 / nu0 == pytest.approx(c["M0"] / (2 * np.pi * r1**2 * p0))


def test_couette_small_viscosity_and_inertial_pressure():
    r0, omega0, p0 = 0.05, 2.0, 500.0
    eta = 1e-3
    c = ah.couette_flow(r0, omega0, eta, p0, FR0)
    assert (c["r1"] - r0) / r0 == pytest.approx(eta * omega0 * c["nu0"] / p0, rel=1e-5)
    # (4.5) against quadrature of rho_* omega^2 r
    c = ah.couette_flow(r0, omega0, 40.0, p0, FR0)
    rho_star = 1300.0
    for r in [r0, 0.5 * (r0 + c["r1"])]:
        integ = quad(lambda x: ah.couette_omega(x, r0, c["r1"], omega0) ** 2 * x, c["r1"], r)[0]
        assert ah.couette_inertial_pressure(r, c["r1"], c["A"], c["p1"], rho_star) == pytest.approx(
            c["p1"] + rho_star * integ, rel=1e-10)


# =========================================================================== sec. 5
def test_onset_slope_relations():
    for fr in [0.1, 0.3, 0.5, 0.7, 0.85]:
        a0 = ah.onset_slope(fr)
        assert 1 / np.tan(np.radians(a0)) == pytest.approx(ah.nu_of_friction(fr))
        assert ah.friction_of_onset_slope(a0) == pytest.approx(fr)
    assert ah.onset_slope(0.5) == pytest.approx(np.degrees(np.arctan(np.sqrt(3 / 8))))
    # at alpha0 the initial rate of (5.5) vanishes (limit equilibrium), positive above
    a0 = ah.onset_slope(FR0)
    assert ah.inclined_plane_rate(1.0, 1.0, a0, 0.0, FR0, KS, N) == pytest.approx(0.0, abs=1e-14)
    assert ah.inclined_plane_rate(1.0, 1.0, a0 + 1, 0.0, FR0, KS, N) > 0


@pytest.mark.parametrize("variable", [False, True])
@pytest.mark.parametrize("k", [1.001, 1.05, 1.15, 1.24])
def test_inclined_plane_chi_is_cone_boundary(k, variable):
    """(5.2) with kinematics (5.1): friction gamma(h) = theta(h), l1 = k^(1+nu_bar) (eigh).
    Swapping the exponents in *both* factors gives the same product, so that OCR slip
    would be harmless; a reading with the exponents k^(+-1+nb) -> k^(1+-nb) fails."""
    fr = float(ah.friction_of_stretch(k, FR0, KS, N)) if variable else FR0
    nb = float(ah.nu_bar_of_nu(ah.nu_of_friction(fr)))
    chi = ah.inclined_plane_chi(k, nb)
    F = ah.inclined_plane_deformation_gradient(chi, k)
    h = ah.hencky_strain(F)
    assert ah.volume_strain(h) == pytest.approx(np.log(k), rel=1e-12)
    assert fr * ah.shear_intensity_strain(h) == pytest.approx(np.log(k), rel=1e-9)
    assert np.linalg.eigvalsh(F @ F.T).max() == pytest.approx(k ** (1 + nb), rel=1e-10)
    np.testing.assert_allclose(ah.inclined_plane_hencky(k, nb), h, atol=1e-12)
    both_swapped = np.sqrt((k ** (-1 - nb) - 1) * (1 - k ** (-1 + nb)))
    assert both_swapped == pytest.approx(chi, rel=1e-12)
    wrong = np.sqrt((k ** (1 + nb) - 1) * (1 - k ** (1 - nb)))
    hs = ah.hencky_strain(ah.inclined_plane_deformation_gradient(wrong, k))
    assert abs(fr * ah.shear_intensity_strain(hs) - np.log(k)) > 1e-4 * np.log(k)


def _kchi(k):
    return k * ah.inclined_plane_chi(k, ah.nu_bar_of_nu(nu_at(k)))


@pytest.mark.parametrize("k", [1.0, 1.0001, 1.02, 1.1, 1.2, 1.245])
def test_inclined_plane_dKdk_against_finite_differences(k):
    an = ah.inclined_plane_dKdk(k, FR0, KS, N)
    if k == 1.0:
        assert an == pytest.approx(ah.nu_of_friction(FR0))  # (5.8): (k chi)' -> nu0
        d = 1e-7
        assert (_kchi(1 + d) - _kchi(1.0)) / d == pytest.approx(an, rel=1e-5)
        return
    d = 1e-6 * (k - 1) if k < 1.001 else 1e-7
    assert an == pytest.approx((_kchi(k + d) - _kchi(k - d)) / (2 * d), rel=1e-6)


def test_inclined_plane_dKdk_sympy():
    sp = pytest.importorskip("sympy")
    k = sp.symbols("k", positive=True)
    fr = FR0 * ((KS - k) / (KS - 1)) ** sp.Rational(1, 2)
    nb = sp.sqrt(1 / fr**2 - sp.Rational(1, 3))
    K = sp.sqrt((k**nb - k) * (k - k**-nb))
    dK = sp.lambdify(k, sp.diff(K, k))
    for kv in [1.03, 1.12, 1.21]:
        assert ah.inclined_plane_dKdk(kv, FR0, KS, N) == pytest.approx(float(dK(kv)), rel=1e-10)


def _stress_ratio_numeric(k, m_over_eta=0.0):
    """sigma^c/p(sigma^c) from the elastic projection + q just past the dilatancy surface,
    with h from eigh of (5.1)+(5.2)."""
    nb = float(ah.nu_bar_of_nu(nu_at(k)))
    h = ah.hencky_strain(ah.inclined_plane_deformation_gradient(ah.inclined_plane_chi(k, nb), k))
    sig = ah.quasi_static_stress(h - 1e-9 * I3, 30.0, 10.0, 1.0, FR0, 1.0 / KS, N)
    return sig / ah.pressure(sig)


@pytest.mark.parametrize("k", [1.0002, 1.03, 1.1, 1.2, 1.24])
def test_inclined_plane_ratio_against_numerical_stress(k):
    Sh = _stress_ratio_numeric(k)
    assert ah.inclined_plane_ratio(k, FR0, KS, N) == pytest.approx(Sh[0, 1] / Sh[1, 1], rel=2e-5)
    # (5.4): sigma_ii/p = (h_ii/theta - 1/3) 2 friction^2/f - 1
    nb = float(ah.nu_bar_of_nu(nu_at(k)))
    h = ah.inclined_plane_hencky(k, nb)
    fr, f = float(ah.friction_of_stretch(k, FR0, KS, N)), float(ah.f_of_stretch(k, KS, N))
    for i in range(3):
        assert (h[i, i] / np.log(k) - 1 / 3) * 2 * fr**2 / f - 1 == pytest.approx(Sh[i, i],
                                                                                  rel=2e-5)
    assert 2 * fr**2 * h[0, 1] / (np.log(k) * f) == pytest.approx(Sh[0, 1], rel=2e-5)
    assert Sh[1, 1] < 0  # p(sigma^c) > 0 with sigma22 < 0


def test_inclined_plane_small_strain_limit_58():
    for k in [1 + 1e-7, 1 + 1e-5]:
        fr, f = float(ah.friction_of_stretch(k, FR0, KS, N)), float(ah.f_of_stretch(k, KS, N))
        nu = ah.nu_of_friction(fr)
        assert ah.inclined_plane_ratio(k, FR0, KS, N) == pytest.approx(nu / (4 / 3 - f / fr**2),
                                                                       rel=1e-4)


@pytest.mark.parametrize("k", [1.0, 1.001, 1.05, 1.15, 1.23])
@pytest.mark.parametrize("m_over_eta", [0.0, 0.7])
def test_inclined_plane_rate_solves_equilibrium(k, m_over_eta):
    """kdot of (5.5) vs a direct 2x2 solve of sigma^c + sigma^v = equilibrium stresses, with
    sigma^c = P * (numerical limit-state direction), sigma^v = Stokes(e) and
    e from dv1/dx2 = (k chi)' kdot/k (finite differences), dv2/dx2 = kdot/k."""
    eta, S, alpha = 1.0, 2.0, 45.0
    m = m_over_eta * eta
    kk = max(k, 1.0 + 1e-6)
    Sh = _stress_ratio_numeric(kk)
    d = 1e-7
    G = (_kchi(kk + d) - _kchi(kk - d)) / (2 * d)
    grad = np.zeros((3, 3))
    grad[0, 1], grad[1, 1] = G / kk, 1.0 / kk          # per unit kdot; grad[i, j] = dv_i/dx_j
    e = 0.5 * (grad + grad.T)
    V = (m - 2 * eta / 3) * np.trace(e) * I3 + 2 * eta * e
    a = np.radians(alpha)
    M = np.array([[Sh[0, 1], V[0, 1]], [Sh[1, 1], V[1, 1]]])
    P, kdot = np.linalg.solve(M, [S * np.sin(a), -S * np.cos(a)])
    assert P > 0
    rate = ah.inclined_plane_rate(kk, S / eta, alpha, m_over_eta, FR0, KS, N)
    assert rate == pytest.approx(kdot, rel=1e-4)
    printed = ah.inclined_plane_rate(kk, S / eta, alpha, m_over_eta, FR0, KS, N,
                                     normal_viscosity=1 / 3)
    if k <= 1.05:   # the printed m + eta/3 is not Stokes' law (matters while (k chi)' is small)
        assert abs(printed - kdot) > 1e-3 * kdot


FIG6 = dict(alpha_deg=45.0, R=1.0, m_over_eta=0.0, friction0=FR0, stretch_star=KS, n=N)


def test_inclined_plane_transient_fig6_qualitative():
    xi = np.linspace(0.0, 1.0, 21)
    t = np.array([0.0, 0.5, 1.0, 2.0, 5.0, 10.0, 50.0])
    K = ah.inclined_plane_transient(xi, t, **FIG6)
    assert K.shape == (t.size, xi.size)
    np.testing.assert_allclose(K[0], 1.0)
    np.testing.assert_allclose(K[:, -1], 1.0)               # free surface: kdot -> 0
    assert np.all(K < KS) and np.all(K >= 1.0)
    assert np.all(np.diff(K, axis=0) >= -1e-12)              # dilates monotonically in time
    assert np.all(np.diff(K[1:], axis=1) < 0)                # ... from the bottom up
    assert KS - K[t == 10.0, 0][0] < 0.005                   # lower part close to k*
    assert K[t == 1.0, -2][0] - 1.0 < 0.02                   # near the surface k ~ 1
    assert K[t == 50.0, 0][0] > K[t == 10.0, 0][0]


def test_inclined_plane_transient_universal_curve_and_direct_solve():
    """kappa(t, xi2) = K(R (1 - xi2/a0) t): compare with per-depth Radau solves of the
    dimensional ODE eta kdot (...) = k rho0 g (a0 - xi2)(...)."""
    rho0, g, a0, eta, v0 = 1500.0, 9.81, 0.2, 300.0, 0.05
    R = rho0 * g * a0**2 / (eta * v0)
    xi = np.array([0.0, 0.3, 0.8])
    tn = np.array([0.05, 0.2, 1.0])
    K = ah.inclined_plane_transient(xi, tn, 45.0, R, 0.3, FR0, KS, N)
    for j, x in enumerate(xi):
        load = rho0 * g * (a0 - x * a0) / eta
        sol = solve_ivp(lambda _t, y: [ah.inclined_plane_rate(y[0], load, 45.0, 0.3, FR0, KS, N)],
                        (0.0, tn[-1] * a0 / v0), [1.0], method="Radau", t_eval=tn * a0 / v0,
                        rtol=1e-9, atol=1e-12)
        np.testing.assert_allclose(K[:, j], sol.y[0], rtol=1e-6)


def test_inclined_plane_steady_state_reached_above_onset_only():
    xi = np.array([0.0, 0.5, 0.9])
    for alpha in [35.0, 45.0, 60.0]:        # above alpha0 = 31.48 deg
        K = ah.inclined_plane_transient(xi, [1e4], alpha, 1.0, 0.0, FR0, KS, N)
        assert np.all(KS - K < 2e-3)
    for alpha in [20.0, 31.0]:              # below: no motion under its own weight
        K = ah.inclined_plane_transient(xi, [1e4], alpha, 1.0, 0.0, FR0, KS, N)
        np.testing.assert_allclose(K, 1.0)
    # the driving term sin(a) + r(k) cos(a) stays positive for all 1 <= k < k* above alpha0,
    # because r increases monotonically from -1/nu0 to 0: no intermediate equilibrium
    ks = np.linspace(1.0, KS - 1e-6, 200)
    r = np.array([ah.inclined_plane_ratio(x, FR0, KS, N) for x in ks])
    assert (r[0] == pytest.approx(-1 / ah.nu_of_friction(FR0)) and np.all(np.diff(r) > 0)
            and r[-1] < 0)


def test_inclined_plane_steady_velocity_profile():
    rho0, g, a0, eta, alpha = 1500.0, 9.81, 0.2, 300.0, 45.0
    rho_star, a_star = rho0 / KS, a0 * KS
    assert rho_star * a_star == pytest.approx(rho0 * a0)   # mass per unit area conserved
    x = np.linspace(0, a_star, 7)
    v = ah.inclined_plane_steady_velocity(x, alpha, rho_star, g, a_star, eta)
    sa = np.sin(np.radians(alpha))
    # eta dv1/dx2 = sigma12 = rho_* g (a_* - x2) sin(alpha), v1(0) = 0 (adhesion)
    for xv, vv in zip(x, v):
        integ = quad(lambda s: rho_star * g * (a_star - s) * sa / eta, 0.0, xv)[0]
        assert vv == pytest.approx(integ, rel=1e-12, abs=1e-15)
    d = 1e-6
    assert (ah.inclined_plane_steady_velocity(a_star + d, alpha, rho_star, g, a_star, eta)
            - ah.inclined_plane_steady_velocity(a_star - d, alpha, rho_star, g, a_star,
                                                eta)) == pytest.approx(0, abs=1e-12)


# =========================================================================== sec. 6
def test_plate_layer_thickness():
    p0, eta, rho_star, g, v0 = 800.0, 20.0, 1300.0, 9.81, 0.3
    nu0 = float(ah.nu_of_friction(FR0))
    a = ah.plate_layer_thickness(p0, eta, rho_star, g, nu0, v0)
    assert a > 0
    assert p0 * a + rho_star * g * a**2 == pytest.approx(eta * nu0 * v0, rel=1e-12)
    q0 = ah.plate_shear_stress(eta, v0, a)
    p1 = p0 + rho_star * g * a
    assert q0 == pytest.approx(p1 / nu0)       # shear continuity with the dead-zone limit state
    assert q0 > p0 / nu0                        # above the threshold q0* = p0/nu0
    nu0_b, eta_b = ah.plate_inverse(q0, a, p0, rho_star, g, v0)
    assert nu0_b == pytest.approx(nu0) and eta_b == pytest.approx(eta)
    # limits
    aw = ah.plate_layer_thickness_weightless(eta, rho_star, g, nu0, v0)
    assert ah.plate_layer_thickness(1e-9, eta, rho_star, g, nu0, v0) == pytest.approx(aw, rel=1e-6)
    small = 1e-4
    assert ah.plate_layer_thickness(p0, small, rho_star, g, nu0, v0) == pytest.approx(
        ah.plate_layer_thickness_small_eta(p0, small, nu0, v0), rel=1e-6)


def test_plate_onset_and_dead_zone_stresses_on_cone():
    p0, eta, rho0, g, v0 = 800.0, 20.0, 1625.0, 9.81, 0.3
    rho_star = rho0 / KS
    nu0 = float(ah.nu_of_friction(FR0))
    sx, sy, sz, sxy = ah.plate_onset_stresses(p0, FR0)
    sig = np.array([[sx, sxy, 0], [sxy, sy, 0], [0, 0, sz]])
    assert sy == -p0 and ah.shear_intensity(sig) == pytest.approx(FR0 * ah.pressure(sig))
    a = ah.plate_layer_thickness(p0, eta, rho_star, g, nu0, v0)
    p1 = p0 + rho_star * g * a
    for y in [-a, -a - 0.01, -a - 0.3, -a - 3.0]:
        sx, sy, sz, sxy = ah.plate_dead_zone_stresses(y, p0, a, rho0, rho_star, g, FR0)
        sig = np.array([[sx, sxy, 0], [sxy, sy, 0], [0, 0, sz]])
        assert ah.shear_intensity(sig) == pytest.approx(FR0 * ah.pressure(sig), rel=1e-10)
        assert sxy == pytest.approx(p1 / nu0)
        assert sy == pytest.approx(-(p1 - rho0 * g * (y + a)))
    # continuous with (6.1) (p0 -> p1) at the interface y = -a
    sx, sy, _, _ = ah.plate_dead_zone_stresses(-a, p0, a, rho0, rho_star, g, FR0)
    assert sx == pytest.approx(-p1 * (1 + 2 / nu0**2)) and sy == pytest.approx(-p1)


def test_plate_dead_zone_is_the_less_compressive_cone_root():
    """With sigma_y, sigma_xy fixed and sigma_x = sigma_z, the cone condition tau = friction0 p
    has two roots in sigma_x (found here numerically); the seed's formula is the larger
    (less compressive, 'active') one.  Both roots merge at the interface p2 = p1."""
    from scipy.optimize import brentq

    p0, eta, rho0, g, v0 = 800.0, 20.0, 1625.0, 9.81, 0.3
    rho_star = rho0 / KS
    nu0 = float(ah.nu_of_friction(FR0))
    a = ah.plate_layer_thickness(p0, eta, rho_star, g, nu0, v0)
    for y in [-a - 0.05, -a - 1.0]:
        sx, sy, _, sxy = ah.plate_dead_zone_stresses(y, p0, a, rho0, rho_star, g, FR0)

        def cone(x):
            sig = np.array([[x, sxy, 0], [sxy, sy, 0], [0, 0, x]])
            return ah.shear_intensity(sig) - FR0 * ah.pressure(sig)

        # cone(x) < 0 between the roots; its minimum is at the merged-root value
        xm = -(-sy) * (1 + 2 / nu0**2)
        hi = brentq(cone, xm, 0.0 if cone(0.0) > 0 else 10 * abs(sy))
        lo = brentq(cone, -50 * abs(sy), xm)
        assert sx == pytest.approx(hi, rel=1e-9)
        assert lo < hi


@pytest.mark.parametrize("n", [0.0, 0.5, 2.0])
def test_friction_law_is_zero_below_the_critical_density_for_every_exponent(n):
    """(1.8): ϰ = 0 for ρ < ρ* whatever n, also n = 0 (0**0 = 1 gave ϰ0 there), as the FE
    material; at ρ0 (κ = 1) ϰ = ϰ0."""
    from fenicsgran.config import load_config
    from fenicsgran.registry import build_material

    rho0, rho_star, fr0 = 1600.0, 1280.0, 0.5
    below = np.array([1000.0, 1200.0, 1279.0])
    assert np.all(ah.friction_of_density(below, fr0, rho0, rho_star, n) == 0.0)
    assert np.all(ah.friction_of_stretch(rho0 / below, fr0, rho0 / rho_star, n) == 0.0)
    assert ah.friction_of_density(rho0, fr0, rho0, rho_star, n) == pytest.approx(fr0, rel=1e-12)
    assert ah.friction_of_stretch(1.0, fr0, rho0 / rho_star, n) == pytest.approx(fr0, rel=1e-12)
    # the FE material of the same law gives 0 there too
    mat = build_material(load_config("inclined_plane", overrides=[f"material.n={n}"]))
    assert np.all(np.asarray(mat.friction(below)) == 0.0)
