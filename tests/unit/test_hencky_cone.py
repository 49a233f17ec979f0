"""Hencky-cone model at material points against the seed's closed forms (numpy backend).

The same ``update`` builds the FE residual through UFL (see test_hencky_cone_ufl below).
Rigid limit: moduli k = μ = 1e12 Pa against p0 = 1e4 Pa (elastic strains ~1e-8).
"""
import math

import numpy as np
import pytest
from scipy.optimize import brentq

from fenicsgran import analytic_hencky as ah
from fenicsgran.materials.hencky_cone import HenckyCone, HenckyConeConfig, hencky_strain
from fenicsgran.materials.ops import NUMPY

RIGID = dict(k=1e12, mu=1e12)


def material(**kw):
    return HenckyCone(HenckyConeConfig(**kw))


def quasi_static(mat, F):
    """σ without the viscous part (F_prev = F: no rate)."""
    return mat.update(F, F, {}, 1.0)


def shear_F(chi, stretch):
    """Kinematics (1.2): x1 = ξ1, x2 = ξ2 + χ ξ1, x3 = κ ξ3."""
    return np.array([[1.0, 0.0, 0.0], [chi, 1.0, 0.0], [0.0, 0.0, stretch]])


def stretch_under_axial_pressure(mat, chi, p0):
    """κ at which σ33 = −p0 for the shear χ (quasi-static)."""
    g = lambda k: quasi_static(mat, shear_F(chi, k))["sigma"][2, 2] + p0  # noqa: E731
    return brentq(g, 0.9, 10.0, xtol=1e-15, rtol=1e-15, maxiter=500)


def test_hencky_strain_exact_and_smooth_at_rest():
    rng = np.random.default_rng(1)
    for _ in range(20):
        F = np.eye(3)
        F[:2, :2] += 0.4 * rng.standard_normal((2, 2))
        F[2, 2] = 0.7 + rng.random()
        if np.linalg.det(F[:2, :2]) <= 0.1:
            continue
        assert np.allclose(hencky_strain(F, NUMPY), ah.hencky_strain(F), atol=1e-13)
    # near and at F = I (coincident eigenvalues) h ≈ sym(F − I); the series branch is exact
    for eps in (0.0, 1e-9, 1e-5, 1e-3):
        F = np.eye(3) + eps * np.array([[0.3, 1.0, 0.0], [0.2, -0.4, 0.0], [0.0, 0.0, 0.5]])
        assert np.allclose(hencky_strain(F, NUMPY),
                           ah.hencky_strain(F) if eps else np.zeros((3, 3)),
                           atol=1e-15 + 1e-12 * eps)


@pytest.mark.parametrize("friction0", [0.3, 0.5, 0.7])
def test_cone_projection_matches_the_independent_one(friction0):
    """σᶜ of the model (constant friction: n = 0) is ρ sᵖ with sᵖ from analytic_hencky."""
    mat = material(k=2e8, mu=1e8, kappa0=friction0, n=0.0, rho_star=1.0)
    rng = np.random.default_rng(2)
    for _ in range(30):
        F = np.eye(3)
        F[:2, :2] += 0.05 * rng.standard_normal((2, 2))
        F[2, 2] = 1 + 0.05 * rng.standard_normal()
        h = ah.hencky_strain(F)
        s = ah.hooke_s(h, 2e8, 1e8, 1600.0)
        rho = 1600.0 / np.linalg.det(F)
        expected = rho * ah.cone_projection(s, friction0, 2e8, 1e8)
        assert np.allclose(quasi_static(mat, F)["sigma"], expected, rtol=1e-9, atol=1e-6)


@pytest.mark.parametrize("n,rho_star", [(0.0, 1.0), (0.5, 1280.0), (1.0, 1400.0)])
def test_energy_balance_on_a_loading_unloading_path(n, rho_star):
    """σ:e = ρ dΦ/dt + m θ(e)² + η γ(e)² along a path that shears, dilates and unloads
    (seed, after (2.7)).  This checks σᶜ = ρ ∂Φ/∂h including the
    corrective pressure q of the density dependence (2.5)."""
    mat = material(k=5e7, mu=3e7, m=2e3, eta=5e3, kappa0=0.5, n=n, rho_star=rho_star)

    def F(t):   # shear up to t = 1, then back; a little extension all along
        chi = 0.3 * (t if t < 1 else 2 - t)
        return np.array([[1.0 + 0.01 * t, 0.0, 0.0], [chi, 1.0 + 0.02 * math.sin(t), 0.0],
                         [0.0, 0.0, 1.0]])

    dt = 1e-6
    worst = 0.0
    for t in np.linspace(0.05, 1.95, 38):   # avoids the corner of the path at t = 1
        Fm, F0, Fp = F(t - dt), F(t), F(t + dt)
        L = (Fp - Fm) / (2 * dt) @ np.linalg.inv(F0)
        e = (L + L.T) / 2
        # rate (F − F_prev)/dt = central difference
        out = mat.update(F0, F0 - (Fp - Fm) / 2, {}, dt)
        sigma, rho = out["sigma"], out["fields"]["density"]
        power = np.sum(sigma * e)
        rate_phi = rho * (mat.free_energy(Fp) - mat.free_energy(Fm)) / (2 * dt)
        ed = e - np.trace(e) / 3 * np.eye(3)
        dissipation = 2e3 * np.trace(e) ** 2 + 5e3 * 2 * np.sum(ed * ed)
        worst = max(worst, abs(power - rate_phi - dissipation) / (abs(power) + 1.0))
    assert worst < 1e-7, worst


@pytest.mark.parametrize("friction0", [0.4, 0.6])
def test_dilatancy_curve_17_in_the_rigid_limit(friction0):
    """Combined extension and shear (1.2) under a small axial pressure: the stretch κ(χ)
    follows the dilatancy curve (1.7) χ = κ^{ν/2} − κ^{−ν/2}; the strain stays in the cone C
    (ϰγ(h) ≤ θ(h) up to the elastic strain)."""
    mat = material(kappa0=friction0, n=0.0, rho_star=1.0, **RIGID)
    nu = ah.nu_of_friction(friction0)
    for chi in (0.05, 0.2, 0.5, 1.0, 2.0):
        k = stretch_under_axial_pressure(mat, chi, p0=1e4)
        assert chi == pytest.approx(k ** (nu / 2) - k ** (-nu / 2), rel=1e-5)
        h = hencky_strain(shear_F(chi, k), NUMPY)
        hd = h - np.trace(h) / 3 * np.eye(3)
        gamma = math.sqrt(2 * np.sum(hd * hd))
        assert friction0 * gamma - np.trace(h) < 1e-6


def test_uniform_shear_under_axial_pressure_33_and_34():
    """Stresses of uniform shear after axial compression p0 with ϰ(ρ) (1.8): the model's
    σ at the stretch reached under σ33 = −p0 equals (3.3); near the onset (κ → 1) they
    tend to (3.4) σ11 = σ22 = −p0(1 + 2/ν0²), σ12 = p0/ν0."""
    p0, kappa0, kstar, n = 1e4, 0.5, 1.25, 0.5
    mat = material(kappa0=kappa0, n=n, rho0=1600.0, rho_star=1600.0 / kstar, **RIGID)
    for chi in (0.02, 0.1, 0.3, 0.6):
        k = stretch_under_axial_pressure(mat, chi, p0)
        sig = quasi_static(mat, shear_F(chi, k))["sigma"]
        ref = ah.uniform_shear_stresses(k, p0, kappa0, stretch_star=kstar, n=n)
        # (1.2) has the shear in x1-x2 with x2 displaced along x1: σ12 and both normal stresses
        for (i, j), key in (((0, 0), "s11"), ((1, 1), "s22"), ((0, 1), "s12")):
            assert sig[i, j] == pytest.approx(float(ref[key]), rel=2e-4), (chi, key)
    s11, s22, s33, s12 = ah.uniform_shear_onset(p0, kappa0)
    nu0 = ah.nu_of_friction(kappa0)
    assert (s11, s22, s33, s12) == pytest.approx(
        (-p0 * (1 + 2 / nu0**2), -p0 * (1 + 2 / nu0**2), -p0, p0 / nu0), rel=1e-12)
    k = stretch_under_axial_pressure(mat, 1e-4, p0)
    sig = quasi_static(mat, shear_F(1e-4, k))["sigma"]
    assert [sig[0, 0], sig[1, 1], sig[2, 2], sig[0, 1]] == pytest.approx([s11, s22, s33, s12],
                                                                          rel=2e-3)


def test_ufl_tangent_is_finite_and_exact_at_rest_and_in_flow():
    """The UFL form of the same update, differentiated by UFL, against numpy central
    differences: in compression (inside the cone, coincident in-plane eigenvalues) and at a
    dilating, shearing state; and the Hencky strain's derivative at F = I is sym (finite)."""
    import ufl
    from mpi4py import MPI
    from dolfinx import fem, mesh as dmesh
    from petsc4py import PETSc
    from fenicsgran import compat
    from fenicsgran.materials.ops import ufl_ops

    mat = material(k=1e7, mu=5e6, kappa0=0.5, n=0.5, rho_star=1280.0)
    m = dmesh.create_unit_square(MPI.COMM_SELF, 1, 1)
    Fc = fem.Constant(m, PETSc.ScalarType(np.eye(3)))
    Fv = ufl.variable(Fc)
    dh = ufl.diff(hencky_strain(Fv, ufl_ops()), Fv)
    pts = compat.quadrature_points(m, 1)
    dh_I = compat.eval_expression(fem.Expression(dh, pts), m,
                                  np.array([0], dtype=np.int32)).reshape(3, 3, 3, 3)
    sym = 0.5 * (np.einsum("ik,jl->ijkl", np.eye(3), np.eye(3))
                 + np.einsum("il,jk->ijkl", np.eye(3), np.eye(3)))
    # the formulations have an in-plane block and a diagonal out-of-plane stretch
    support = [(0, 0), (0, 1), (1, 0), (1, 1), (2, 2)]
    for (i, j) in support:
        for (k, l) in support:
            assert dh_I[i, j, k, l] == pytest.approx(sym[i, j, k, l], abs=1e-12)
    for F0 in (np.diag([0.995, 0.995, 1.0]), shear_F(0.4, 1.1)):
        Fc = fem.Constant(m, PETSc.ScalarType(F0))
        Fv = ufl.variable(Fc)
        sig = mat.update(Fv, Fv, {}, 1.0, ops=ufl_ops())["sigma"]
        dsig = ufl.diff(sig, Fv)
        pts = compat.quadrature_points(m, 1)
        tangent = compat.eval_expression(fem.Expression(dsig, pts), m,
                                         np.array([0], dtype=np.int32))
        tangent = tangent.reshape(-1, 3, 3, 3, 3)[0]
        assert np.all(np.isfinite(tangent))
        for (a, b) in ((0, 0), (1, 0), (0, 1), (1, 1)):
            d = np.zeros((3, 3))
            d[a, b] = 1e-7
            fd = (quasi_static(mat, F0 + d)["sigma"] - quasi_static(mat, F0 - d)["sigma"]) / 2e-7
            assert np.allclose(tangent[:, :, a, b], fd, rtol=1e-5,
                               atol=1e-5 * np.abs(fd).max() + 1e-3)


@pytest.mark.parametrize("angle_deg", [1.0, 10.0, 30.0])
def test_a_rigid_rotation_of_the_step_rotates_the_stress_and_adds_no_viscous_stress(angle_deg):
    """Objectivity of the discrete update: F = Q F_n with Q a rotation gives σ = Q σ(F_n) Qᵀ
    and no viscous stress, at any angle of the step (F_n a compaction, so that σ(F_n) is not
    isotropic; with Ḟ F⁻¹ at the end of the step instead of its midpoint a 10° step gave
    1.6e4 Pa of viscous stress); and a simple shear step's strain rate is exact."""
    mat = material(kappa0=0.5, n=0.5, rho0=1600.0, rho_star=1280.0, k=1e7, mu=5e6,
                   eta=1e4, m=2e3)
    Fn = np.diag([0.98, 0.97, 1.0])
    Fn[0, 1] = 0.01
    t = math.radians(angle_deg)
    Q = np.array([[math.cos(t), -math.sin(t), 0.0], [math.sin(t), math.cos(t), 0.0],
                  [0.0, 0.0, 1.0]])
    dt = 0.01
    rotated = mat.update(Q @ Fn, Fn, {}, dt)["sigma"]
    at_rest = mat.update(Fn, Fn, {}, dt)["sigma"]
    assert np.abs(rotated - Q @ at_rest @ Q.T).max() < 1e-9 * np.abs(at_rest).max()
    # simple shear γ̇ in x1–x2 from a sheared state: e = γ̇/2 (e1⊗e2 + e2⊗e1), exactly
    gdot = 0.5
    F0 = np.eye(3) + 0.3 * np.outer([1.0, 0, 0], [0, 1.0, 0])
    F1 = F0 + gdot * dt * np.outer([1.0, 0, 0], [0, 1.0, 0])
    rate = mat.update(F1, F0, {}, dt)["fields"]["shear_rate"]
    assert rate == pytest.approx(gdot, rel=1e-12)
