"""Drucker–Prager cone of the Nikolaevskii model: invariants, Perzyna return,
hardening laws (seed nikolaevskii-1975 (1.1)-(1.3), (4.3), (4.4)) and the
consistent tangent of the UFL update against finite differences of the numpy one.

Tension positive; f = √J2 + α(σ_m − H), dε^p = dγ (s/(2√J2) + Λ/3 I).
"""
import math

import numpy as np
import pytest

from fenicsgran.materials.cone import (drucker_prager_yield, mean_stress, perzyna_cone_return,
                                       sqrt_J2)
from fenicsgran.materials.nikolaevskii import (NikolaevskiiConfig, NikolaevskiiPerzyna,
                                               dilatancy_rate, friction_hardening)

RNG = np.random.default_rng(20240517)
E, NU = 50e6, 0.3
K, G = E / (3 * (1 - 2 * NU)), E / (2 * (1 + NU))
ALPHA, LAM, H = 0.55, 0.2, 10e3


def random_symmetric(n, scale=1e5):
    A = RNG.normal(scale=scale, size=(n, 3, 3))
    return 0.5 * (A + np.swapaxes(A, 1, 2))


def dev(A):
    return A - np.trace(A, axis1=-2, axis2=-1)[..., None, None] / 3 * np.eye(3)


# --------------------------------------------------------------------------- invariants
def test_sqrt_J2_is_nikolaevskii_tau():
    """(2/√3) τ = √J2 with the seed's
    τ² = 1/8{(σ11−σ22)² + (σ11−σ33)² + (σ22−σ33)² + 6(σ12²+σ23²+σ13²)}."""
    S = random_symmetric(200)
    tau2 = ((S[:, 0, 0] - S[:, 1, 1]) ** 2 + (S[:, 0, 0] - S[:, 2, 2]) ** 2
            + (S[:, 1, 1] - S[:, 2, 2]) ** 2
            + 6 * (S[:, 0, 1] ** 2 + S[:, 1, 2] ** 2 + S[:, 0, 2] ** 2)) / 8
    np.testing.assert_allclose(sqrt_J2(S), 2 / math.sqrt(3) * np.sqrt(tau2), rtol=1e-12)
    # and J2 = s:s/2, independent of the mean stress
    np.testing.assert_allclose(sqrt_J2(S + 7e4 * np.eye(3)), sqrt_J2(S), rtol=1e-10)
    np.testing.assert_allclose(sqrt_J2(S) ** 2, np.einsum("...ij,...ij", dev(S), dev(S)) / 2,
                               rtol=1e-10)


def test_mean_stress_sign_convention():
    """Tension positive: σ_m = tr σ/3 = −p; hydrostatic compression is elastic, f = −α(p + H)."""
    p = 2.5e5
    assert mean_stress(-p * np.eye(3)) == pytest.approx(-p)
    assert drucker_prager_yield(-p * np.eye(3), ALPHA, H) == pytest.approx(-ALPHA * (p + H),
                                                                           rel=1e-12)
    # the apex sits at hydrostatic tension σ_m = H
    assert drucker_prager_yield(H * np.eye(3), ALPHA, H) == pytest.approx(0.0, abs=1e-9)
    # uniaxial compression σ_zz = −σ: √J2 = σ/√3, σ_m = −σ/3
    s = 1e5
    sig = np.diag([0, 0, -s])
    assert sqrt_J2(sig) == pytest.approx(s / math.sqrt(3))
    assert drucker_prager_yield(sig, ALPHA,
                                H) == pytest.approx(s / math.sqrt(3) - ALPHA * (s / 3 + H))


# --------------------------------------------------------------------------- the return
def plastic_cone_trials(n):
    """Trial states outside the cone, in compression, with f_trial ≈ 0.2–1 × α(p + H)."""
    p = RNG.uniform(5e4, 2e5, n)
    S = dev(random_symmetric(n))
    q = np.sqrt(np.einsum("...ij,...ij", S, S) / 2)
    target = ALPHA * (p + H) * RNG.uniform(1.2, 2.0, n)
    return S * (target / q)[:, None, None] - p[:, None, None] * np.eye(3)


@pytest.mark.parametrize("visc", [0.0, 3e6])
@pytest.mark.parametrize("soft", [0.0, 2e6])
def test_cone_return_consistency(visc, soft):
    """Backward Euler Perzyna: f(σ_{n+1}, H − h dγ) = (η/Δt) dγ (η = 0: on the cone);
    radial return of s; tr dε^p = Λ dγ and √(2 de^p:de^p) = dγ; σ = σ_tr − C:dε^p."""
    tr = plastic_cone_trials(50)
    ret = perzyna_cone_return(tr, ALPHA, LAM, H, K, G, visc, softening=soft)
    assert not np.any(ret.apex)
    assert np.all(ret.dgamma > 0)
    f_new = drucker_prager_yield(ret.sigma, ALPHA, H - soft * ret.dgamma)
    scale = np.abs(ret.sigma).max()
    np.testing.assert_allclose(f_new, visc * ret.dgamma, rtol=0, atol=1e-10 * scale)
    np.testing.assert_allclose(ret.dgamma,
                               ret.f_trial / (G + ALPHA * K * LAM - ALPHA * soft + visc),
                               rtol=1e-12)
    # radial: s_new ∥ s_trial, shrunk by G dγ in √J2
    np.testing.assert_allclose(
        dev(ret.sigma), dev(tr) * ((sqrt_J2(tr) - G * ret.dgamma) / sqrt_J2(tr))[:, None, None],
        rtol=0, atol=1e-9 * scale)
    dep = ret.deps_p
    np.testing.assert_allclose(np.trace(dep, axis1=1, axis2=2), LAM * ret.dgamma, rtol=1e-12)
    np.testing.assert_allclose(np.sqrt(2 * np.einsum("...ij,...ij", dev(dep), dev(dep))),
                               ret.dgamma, rtol=1e-10)
    elastic_back = (tr - 2 * G * dev(dep)
                    - K * np.trace(dep, axis1=1, axis2=2)[:, None, None] * np.eye(3))
    np.testing.assert_allclose(ret.sigma, elastic_back, rtol=0, atol=1e-9 * scale)


def test_elastic_states_unchanged():
    p = RNG.uniform(5e4, 2e5, 40)
    S = dev(random_symmetric(40))
    q = np.sqrt(np.einsum("...ij,...ij", S, S) / 2)
    tr = (S * (ALPHA * (p + H) * RNG.uniform(0.0, 0.95, 40) / q)[:, None, None]
          - p[:, None, None] * np.eye(3))
    ret = perzyna_cone_return(tr, ALPHA, LAM, H, K, G, 1e6)
    assert np.all(ret.f_trial < 0)
    np.testing.assert_array_equal(ret.sigma, tr)
    np.testing.assert_array_equal(ret.dgamma, 0.0)
    np.testing.assert_array_equal(ret.deps_p, 0.0)


@pytest.mark.parametrize("visc, lam", [(0.0, LAM), (3e6, LAM), (3e6, 0.0)])
def test_apex_regime_closed_form(visc, lam):
    """Hydrostatic tension beyond the apex (σ_m,tr > H): s → 0 and
    σ_m = σ_m,tr − KΛ dγ, dγ = α(σ_m,tr − H)/(αKΛ + η/Δt)  (η = 0: σ_m = H)."""
    sm_tr = H + np.array([1e3, 2e4, 3e5])
    tr = sm_tr[:, None, None] * np.eye(3)
    tr[1, 0, 1] = tr[1, 1, 0] = 50.0   # a small deviator, still inside the apex regime
    ret = perzyna_cone_return(tr, ALPHA, lam, H, K, G, visc)
    assert np.all(ret.apex)
    np.testing.assert_allclose(dev(ret.sigma), 0.0, atol=1e-9 * sm_tr.max())
    dg = ALPHA * (sm_tr - H) / (ALPHA * K * lam + visc)
    np.testing.assert_allclose(ret.dgamma, dg, rtol=1e-12)
    np.testing.assert_allclose(mean_stress(ret.sigma), sm_tr - K * lam * dg, rtol=1e-12)
    # the viscous apex: f = α(σ_m − H) = (η/Δt) dγ
    np.testing.assert_allclose(drucker_prager_yield(ret.sigma, ALPHA, H), visc * ret.dgamma,
                               rtol=1e-9, atol=1e-9 * sm_tr.max())
    if visc == 0.0:
        np.testing.assert_allclose(mean_stress(ret.sigma), H, rtol=1e-12)


@pytest.mark.parametrize("visc", [0.0, 3e6])
def test_continuity_across_cone_apex_boundary(visc):
    """The regimes meet where √J2_tr = G dγ_cone, i.e. √J2_tr* = Gα(σ_m,tr − H)/(αKΛ + η/Δt);
    σ and dγ are continuous there (approached from both sides)."""
    sm_tr = H + 4e4
    d_vol = ALPHA * K * LAM + visc
    q_star = G * ALPHA * (sm_tr - H) / d_vol
    n = dev(random_symmetric(1)[0])
    n /= math.sqrt(np.sum(n * n) / 2)    # √J2(n) = 1
    for eps in (1e-4, 1e-6, 1e-8):
        tr = np.stack([sm_tr * np.eye(3) + q * n for q in (q_star * (1 - eps), q_star * (1 + eps))])
        ret = perzyna_cone_return(tr, ALPHA, LAM, H, K, G, visc)
        assert ret.apex[0] and not ret.apex[1]
        jump = np.abs(ret.sigma[1] - ret.sigma[0]).max()
        assert jump <= 4 * eps * q_star + 1e-9 * sm_tr
        assert abs(ret.dgamma[1] - ret.dgamma[0]) <= 4 * eps * ret.dgamma[0]


# --------------------------------------------------------------------------- hardening laws
@pytest.mark.parametrize("a_star", [0.5, 0.6018, 0.72, 0.76, 0.9])
def test_dilatancy_vanishes_at_critical_friction(a_star):
    """(4.3) Λ = b − √(1 + 2bα* − (α* + 2b)α) with b = √(1 − α*²): Λ(α*) = 0,
    dilation (Λ > 0) on the dense side α > α*, contraction below."""
    assert dilatancy_rate(a_star, a_star) == pytest.approx(0.0, abs=1e-14)
    assert dilatancy_rate(a_star + 0.05, a_star) > 0
    assert dilatancy_rate(a_star - 0.05, a_star) < 0
    b = math.sqrt(1 - a_star**2)
    slope = (dilatancy_rate(a_star + 1e-6, a_star) - dilatancy_rate(a_star - 1e-6, a_star)) / 2e-6
    assert slope == pytest.approx((a_star + 2 * b) / (2 * b), rel=1e-6)
    # the OCR'd b = √(1 − α*) would not vanish at α*: the correction matters
    b_ocr = math.sqrt(1 - a_star)
    assert abs(b_ocr - math.sqrt(1 + 2 * b_ocr * a_star - (a_star + 2 * b_ocr) * a_star)) > 1e-3


def test_friction_hardening_and_critical_friction():
    """(4.4) α(χ=0) = α0, α(χ=1) = α*, linear; α* = sin 2φ0 (seed after (4.3))."""
    assert friction_hardening(0.0, 0.8, 0.72) == pytest.approx(0.8)
    assert friction_hardening(1.0, 0.8, 0.72) == pytest.approx(0.72)
    assert friction_hardening(0.25, 0.8, 0.72) == pytest.approx(0.78)
    cfg = NikolaevskiiConfig(variant="hardening", phi0_deg=23.0, alpha0=0.78)
    assert cfg.critical_friction == pytest.approx(math.sin(math.radians(46.0)))
    assert cfg.critical_friction == pytest.approx(0.7193, abs=1e-4)
    assert NikolaevskiiConfig(variant="hardening", alpha_star=0.74).critical_friction == 0.74
    # the model's state: χ = e_p/e_p* clamped to [0, 1]
    m = NikolaevskiiPerzyna(NikolaevskiiConfig(variant="hardening", alpha0=0.8, alpha_star=0.72,
                                               ep_star=0.01))
    for ep, chi in ((-0.003, 0.0), (0.0, 0.0), (0.004, 0.4), (0.01, 1.0), (0.03, 1.0)):
        a, L = m.friction_and_dilatancy(ep / 3 * np.eye(3), 0.0)
        assert a == pytest.approx(0.8 + (0.72 - 0.8) * chi)
        assert L == pytest.approx(dilatancy_rate(a, 0.72))
    assert m.friction_and_dilatancy(0.01 / 3 * np.eye(3), 0.0)[1] == pytest.approx(0.0, abs=1e-14)


# --------------------------------------------------------------------------- consistent tangent
MATERIALS = {
    "constant_angles": dict(variant="constant_angles", E=E, nu=NU, phi_deg=30.0, psi_deg=10.0,
                            viscosity=1e5, H=H),
    "softening": dict(variant="constant_angles", E=E, nu=NU, phi_deg=30.0, psi_deg=10.0,
                      viscosity=1e5, H=H, softening=1e6, H_residual=1e3),
    "hardening": dict(variant="hardening", E=E, nu=NU, alpha0=0.8, alpha_star=0.72, ep_star=0.01,
                      viscosity=1e5, H=H),
}


class UFLTangent:
    """dσ/dε of the UFL update (ufl.diff w.r.t. a variable strain), compiled once per material
    on a one-cell mesh and evaluated at one point; the state enters through Constants."""

    def __init__(self, material):
        from mpi4py import MPI
        import dolfinx
        import ufl
        from dolfinx import fem
        from fenicsgran import compat
        from fenicsgran.materials.ops import ufl_ops

        self._compat = compat
        self.mesh = dolfinx.mesh.create_unit_square(MPI.COMM_SELF, 1, 1)
        z = np.zeros((3, 3))
        self.c = {k: fem.Constant(self.mesh, z.copy()) for k in ("eps", "sigma0", "eps_p")}
        self.c["gamma_p"] = fem.Constant(self.mesh, 0.0)
        self.c["dt"] = fem.Constant(self.mesh, 1.0)
        eps = ufl.variable(self.c["eps"])
        out = material.update(eps, self.c["sigma0"],
                              {"eps_p": self.c["eps_p"], "gamma_p": self.c["gamma_p"]},
                              self.c["dt"], ops=ufl_ops())
        self.sigma_expr = fem.Expression(out["sigma"], np.array([[1 / 3, 1 / 3]]))
        self.expr = fem.Expression(ufl.diff(out["sigma"], eps), np.array([[1 / 3, 1 / 3]]))
        self.cells = np.array([0], dtype=np.int32)

    def __call__(self, eps, sigma0, eps_p, gamma_p, dt):
        for k, v in (("eps", eps), ("sigma0", sigma0), ("eps_p", eps_p)):
            self.c[k].value[:] = v
        self.c["gamma_p"].value = gamma_p
        self.c["dt"].value = dt
        D = self._compat.eval_expression(self.expr, self.mesh, self.cells).reshape(3, 3, 3, 3)
        s = self._compat.eval_expression(self.sigma_expr, self.mesh, self.cells).reshape(3, 3)
        return D, s


@pytest.fixture(scope="module")
def ufl_tangents():
    cache = {}

    def get(name):
        if name not in cache:
            m = NikolaevskiiPerzyna(NikolaevskiiConfig(**MATERIALS[name]))
            cache[name] = (m, UFLTangent(m))
        return cache[name]
    return get


P0 = 1e5
SIG0 = -P0 * np.eye(3)


def _strain(vol, shear, axial=0.0):
    e = vol / 3 * np.eye(3)
    e[0, 1] = e[1, 0] = shear
    e[0, 2] = e[2, 0] = 0.3 * shear
    e[2, 2] += axial
    e[1, 1] -= 0.4 * axial
    return e


# (material, state name, eps, eps_p, gamma_p, dt, expected regime)
STATES = [
    ("constant_angles", "elastic", _strain(-1e-4, 2e-4), np.zeros((3, 3)), 0.0, 0.1, "elastic"),
    ("constant_angles", "cone", _strain(-1e-3, 4e-3, -1e-3), np.zeros((3, 3)), 0.0, 0.1, "cone"),
    ("constant_angles", "cone, rate-independent", _strain(-1e-3, 4e-3, -1e-3), np.zeros((3, 3)),
     0.0, 1e4, "cone"),
    ("constant_angles", "apex", _strain(3 * (P0 + H + 3e4) / (3 * K), 1e-5), np.zeros((3, 3)), 0.0,
     0.1, "apex"),
    ("softening", "cone", _strain(-1e-3, 4e-3, -1e-3), np.zeros((3, 3)), 1e-3, 0.1, "cone"),
    ("hardening", "cone", _strain(-1e-3, 8e-3, -1e-3), _strain(2e-3, 1e-3), 2e-3, 0.1, "cone"),
    ("hardening", "apex", _strain(3 * (P0 + H + 3e4) / (3 * K), 1e-5), np.zeros((3, 3)), 0.0, 0.1,
     "apex"),
]


def _regime(m, eps, eps_p, gamma_p, dt):
    ee = eps - eps_p
    trial = SIG0 + 2 * m.G * dev(ee) + m.K * np.trace(ee) * np.eye(3)
    a, L = m.friction_and_dilatancy(eps_p, gamma_p)
    ret = perzyna_cone_return(trial, a, L, m.adhesion(gamma_p), m.K, m.G, m.cfg.viscosity / dt,
                              softening=m.softening_modulus(gamma_p))
    if ret.f_trial <= 0:
        return "elastic"
    return "apex" if ret.apex else "cone"


@pytest.mark.parametrize("name, state, eps, eps_p, gamma_p, dt, regime", STATES,
                         ids=[f"{s[0]}-{s[1]}" for s in STATES])
def test_ufl_tangent_matches_numpy_finite_differences(ufl_tangents, name, state, eps, eps_p,
                                                      gamma_p, dt,
                                                      regime):
    """The FE residual is differentiated by UFL: its dσ/dε must be the derivative of the numpy
    update (central differences along the 6 symmetric strain directions)."""
    m, tangent = ufl_tangents(name)
    assert _regime(m, eps, eps_p, gamma_p, dt) == regime
    hist = {"eps_p": eps_p, "gamma_p": gamma_p}
    D, s_ufl = tangent(eps, SIG0, eps_p, gamma_p, dt)
    s_np = m.update(eps, SIG0, hist, dt)["sigma"]
    np.testing.assert_allclose(s_ufl, s_np, rtol=0, atol=1e-9 * np.abs(s_np).max())
    h = 1e-8
    for k, l in ((0, 0), (1, 1), (2, 2), (0, 1), (1, 2), (0, 2)):
        Ekl = np.zeros((3, 3))
        Ekl[k, l] += 0.5
        Ekl[l, k] += 0.5
        fd = (m.update(eps + h * Ekl, SIG0, hist, dt)["sigma"]
              - m.update(eps - h * Ekl, SIG0, hist, dt)["sigma"]) / (2 * h)
        an = np.einsum("ijkl,kl->ij", D, Ekl)
        # + roundoff of the elastic moduli: at the apex fd is exactly 0 on dolfinx 0.5, ~1e-9 on 0.9
        np.testing.assert_allclose(an, fd, rtol=0,
                                   atol=1e-6 * np.abs(fd).max() + 1e-12 * np.abs(D).max(),
                                   err_msg=f"{name} {state}: direction ({k},{l})")
    if regime == "elastic":  # and the elastic one is Hooke's
        Ee = np.zeros((3, 3))
        Ee[0, 1] = Ee[1, 0] = 0.5
        np.testing.assert_allclose(np.einsum("ijkl,kl->ij", D, Ee), 2 * m.G * Ee, atol=1e-6 * m.G)
    if regime == "apex":  # dσ/dε at the apex is isotropic: deviatoric strain does nothing
        Ee = np.zeros((3, 3))
        Ee[0, 1] = Ee[1, 0] = 0.5
        np.testing.assert_allclose(np.einsum("ijkl,kl->ij", D, Ee), 0.0, atol=1e-6 * m.G)


def test_cone_tangent_along_flow_direction_rate_independent():
    """η/Δt → 0, cone regime: for a strain increment along the flow direction
    m = s/(2√J2) + Λ/3 I of the returned state the continuum elastoplastic tangent gives
    C^ep:m = C:m − C:m (n:C:m)/(n:C:m) = 0 (n = s/(2√J2) + α/3 I, n:C:m = G + αKΛ):
    perfectly plastic flow at constant stress.  The radial return reproduces it exactly
    (s_tr/√J2_tr is unchanged and dγ grows by 1), so dσ = 0 along m."""
    m = NikolaevskiiPerzyna(NikolaevskiiConfig(**{**MATERIALS["constant_angles"],
                                                  "viscosity": 1e-6}))
    eps = _strain(-1e-3, 4e-3, -1e-3)
    hist = {"eps_p": np.zeros((3, 3)), "gamma_p": 0.0}
    assert _regime(m, eps, hist["eps_p"], 0.0, 1.0) == "cone"
    sig = m.update(eps, SIG0, hist, 1.0)["sigma"]
    a, L = m.alpha_const, m.Lambda_const
    sn = dev(sig)
    q = math.sqrt(np.sum(sn * sn) / 2)
    nrm = sn / (2 * q) + a / 3 * np.eye(3)
    flw = sn / (2 * q) + L / 3 * np.eye(3)
    Cm = 2 * m.G * dev(flw) + m.K * np.trace(flw) * np.eye(3)
    assert np.sum(nrm * Cm) == pytest.approx(m.G + a * m.K * L, rel=1e-9)
    h = 1e-8
    fd = (m.update(eps + h * flw, SIG0, hist, 1.0)["sigma"]
          - m.update(eps - h * flw, SIG0, hist, 1.0)["sigma"]) / (2 * h)
    np.testing.assert_allclose(fd, 0.0, atol=1e-6 * m.G)
    # whereas a purely elastic response would be C:m, of order G
    assert np.abs(Cm).max() > 0.3 * m.G


def test_softening_step_that_reaches_the_residual_adhesion_is_exact():
    """A step whose softening would carry H below H_res ends on the residual cone:
    f(σ, H(γ_{n+1})) = (η/Δt) dγ holds there too (H = max(H0 − h_s γ, H_res))."""
    import numpy as np
    from fenicsgran.materials.nikolaevskii import NikolaevskiiConfig, NikolaevskiiPerzyna
    from fenicsgran.materials.cone import drucker_prager_yield
    cfg = NikolaevskiiConfig(variant="constant_angles", phi_deg=30.0, psi_deg=5.0, H=50e3,
                             softening=2e7, H_residual=10e3, viscosity=1e4)
    mat = NikolaevskiiPerzyna(cfg)
    dt = 0.01
    hist = {"eps_p": np.zeros((3, 3)), "gamma_p": np.array(0.0)}
    eps = np.diag([0.004, 0.0, -0.02])  # far outside the cone: a large dγ
    out = mat.update(eps, -1e5 * np.eye(3), hist, dt)
    dgamma = float(out["history"]["gamma_p"])
    assert 50e3 - 2e7 * dgamma < 10e3          # softening alone would undershoot H_res
    f = drucker_prager_yield(out["sigma"], mat.alpha_const, mat.adhesion(out["history"]["gamma_p"]))
    assert f == pytest.approx(cfg.viscosity / dt * dgamma, rel=1e-10)
