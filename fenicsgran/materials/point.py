"""Material-point driver: homogeneous stress/strain paths at one point (numpy/scipy).

For the unit tests and for calibrating parameters without a mesh.  Each path
is driven step by step through ``material.update(eps, sigma0, history, dt,
ops=NUMPY)``; the history returned by a step is committed and fed to the next.
On paths with mixed control the unknown strain components of each step are
solved for (Newton with a finite-difference Jacobian, scipy ``root`` as a
fallback) until the prescribed stress components hold to ``tol`` (relative to
the stress scale of the path).

Sign conventions
----------------
Inside the code, and for every tensor returned (``strain``, ``stress``), tension
and extension are **positive** (the convention of :mod:`fenicsgran.materials`).
The scalar series a soil-mechanics user expects are reported in the laboratory
convention and say so in their name's docstring: axial strain and axial stress
of the triaxial test **compression positive**, volume strain **dilation
positive**.  Stresses are in Pa, strains dimensionless, times in s, rates in 1/s.

Every returned series has ``steps + 1`` entries: row 0 is the initial state
(zero strain, stress ``sigma0``), row ``n`` the state after step ``n``.
"""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
import scipy.optimize

from .cone import drucker_prager_yield
from .ops import NUMPY

__all__ = ["TriaxialResult", "ShearResult", "RelaxationResult",
           "drained_triaxial", "simple_shear", "relaxation", "solve_mixed_step"]

TOL = 1e-10
"""Default tolerance on the prescribed stress components, relative to the stress scale."""


# --------------------------------------------------------------------------- helpers
def _initial_history(material):
    """Zero history with the shapes the model declares (``material.history``)."""
    return {name: np.zeros(shape) for name, shape in material.history.items()}


def _copy_history(history):
    return {k: np.array(v, dtype=float, copy=True) for k, v in history.items()}


def _hooke(material, eps):
    """C:ε (Pa) of the isotropic elasticity (``material.K``, ``material.G``)."""
    return 2 * material.G * NUMPY.dev(eps) + material.K * np.trace(eps) * np.eye(3)


def _state(material, history):
    """(α, Λ, χ) at a history state; χ is NaN where the model has no state parameter."""
    alpha, Lam = material.friction_and_dilatancy(history["eps_p"], history["gamma_p"], NUMPY)
    cfg = getattr(material, "cfg", None)
    if cfg is not None and getattr(cfg, "variant", None) == "hardening":
        chi = float(np.clip(np.trace(history["eps_p"]) / cfg.ep_star, 0.0, 1.0))
    else:
        chi = np.nan
    return float(alpha), float(Lam), chi


def solve_mixed_step(material, eps_of_u, residual, u0, sigma0, history, dt, scale, tol=TOL):
    """Solve one step of a mixed strain/stress-controlled path.

    ``eps_of_u(u)`` builds the 3×3 total strain from the unknown strain
    components ``u`` (1-D array); ``residual(sigma)`` returns the violation of
    the prescribed stress components (Pa, same length as ``u``).  Returns
    ``(u, out)`` with ``out`` the dict of ``material.update`` at the solution;
    raises RuntimeError unless ``max|residual| <= tol * scale``.
    """
    def F(u):
        out = material.update(eps_of_u(u), sigma0, history, dt, ops=NUMPY)
        return np.atleast_1d(np.asarray(residual(out["sigma"]), dtype=float)), out

    u = np.array(u0, dtype=float)
    r, out = F(u)
    for _ in range(60):
        if np.max(np.abs(r)) <= tol * scale:
            return u, out
        # central-difference Jacobian (few unknowns); the step only affects convergence speed
        h = 1e-7 * np.maximum(np.abs(u), 1e-5)
        J = np.empty((r.size, u.size))
        for j in range(u.size):
            du = np.zeros_like(u)
            du[j] = h[j]
            J[:, j] = (F(u + du)[0] - F(u - du)[0]) / (2 * h[j])
        try:
            step = np.linalg.solve(J, -r)
        except np.linalg.LinAlgError:
            break
        lam = 1.0
        for _ in range(30):  # backtracking on |r| (kinks at the yield surface)
            r_new, out_new = F(u + lam * step)
            if np.linalg.norm(r_new) < np.linalg.norm(r) or lam < 1e-6:
                break
            lam *= 0.5
        u, r, out = u + lam * step, r_new, out_new
    sol = scipy.optimize.root(lambda v: F(v)[0] / scale, u, method="hybr",
                              options={"xtol": 1e-15})
    r, out = F(sol.x)
    if np.max(np.abs(r)) > tol * scale:
        raise RuntimeError(f"mixed-control step did not converge: residual {r} Pa "
                           f"(tolerance {tol * scale:g} Pa)")
    return sol.x, out


def _check_multiplier(material, old_history, new_history, dt):
    """Refuse a step whose plastic multiplier came out negative: beyond the material's
    ``max_stable_dt`` (which the FE step controller keeps to) the Perzyna return can give
    dγ < 0, an overstress of the wrong sign, where the apex (or a strongly softening or
    compacting cone) divides by a negative modulus."""
    dgamma = float(new_history["gamma_p"]) - float(old_history["gamma_p"])
    if dgamma < 0.0:
        raise ValueError(f"the return gave dγ = {dgamma:.3g} < 0 at dt = {dt:g} s (the "
                         f"material's stable step is {material.max_stable_dt():g} s): take "
                         f"more steps or a larger viscosity")


def _run_path(material, sigma0, eps_known, fill, residual, n_unknown, dt, scale, tol=TOL):
    """Drive ``len(eps_known) - 1`` steps of a mixed-control path.

    ``eps_known[k]`` holds the prescribed strain components of step k (3×3,
    unknown entries arbitrary), ``fill(eps, u)`` inserts the unknowns ``u``.  The material
    starts virgin at σ0 with zero strain (a path cannot start from an earlier path's history
    alone: its strain, and with it the stress in equilibrium with the controls, would be lost).
    """
    hist = _initial_history(material)
    n = len(eps_known)
    strain, stress = np.zeros((n, 3, 3)), np.zeros((n, 3, 3))
    gamma_p, alpha, Lam, chi, hardening = (np.zeros(n) for _ in range(5))
    strain[0] = fill(eps_known[0], np.zeros(n_unknown))
    stress[0] = sigma0
    gamma_p[0] = float(hist["gamma_p"])
    alpha[0], Lam[0], chi[0] = _state(material, hist)
    hardening[0] = material.hardening_modulus(stress[0], hist["eps_p"], hist["gamma_p"])
    u_prev, du = np.zeros(n_unknown), np.zeros(n_unknown)
    for k in range(1, n):
        u, out = solve_mixed_step(material, lambda v, e=eps_known[k]: fill(e, v), residual,
                                  u_prev + du, sigma0, hist, dt, scale, tol)
        du, u_prev = u - u_prev, u  # next guess: extrapolate this increment
        strain[k] = fill(eps_known[k], u)
        stress[k] = out["sigma"]
        _check_multiplier(material, hist, out["history"], dt)
        hist = _copy_history(out["history"])  # commit the state
        gamma_p[k] = float(hist["gamma_p"])
        alpha[k], Lam[k], chi[k] = _state(material, hist)
        hardening[k] = material.hardening_modulus(stress[k], hist["eps_p"], hist["gamma_p"])
    return strain, stress, gamma_p, alpha, Lam, chi, hardening, hist


# --------------------------------------------------------------------------- results
@dataclass
class TriaxialResult:
    """Drained triaxial compression, one entry per step (row 0 = initial state).

    time (s); axial_strain −ε_zz (compression positive); axial_stress −σ_zz (Pa,
    compression positive); deviator q = σ_lat − σ_axial = σ_xx − σ_zz (Pa,
    positive in compression); volume_strain tr ε (dilation positive);
    lateral_strain ε_xx = ε_yy (tension positive, i.e. expansion positive);
    gamma_p the equivalent plastic shear strain γ^p; alpha, Lambda the friction
    and dilatancy of the state after the step; hardening_modulus Rudnicki–Rice's
    plastic modulus h of that state (Pa, the model's ``hardening_modulus``);
    strain, stress the full 3×3 tensors (tension positive); history the final
    history.
    """

    time: np.ndarray
    axial_strain: np.ndarray
    axial_stress: np.ndarray
    deviator: np.ndarray
    volume_strain: np.ndarray
    lateral_strain: np.ndarray
    gamma_p: np.ndarray
    alpha: np.ndarray
    Lambda: np.ndarray
    hardening_modulus: np.ndarray
    strain: np.ndarray
    stress: np.ndarray
    history: dict = field(repr=False)

    @property
    def q(self):
        """Alias of :attr:`deviator`."""
        return self.deviator


@dataclass
class ShearResult:
    """Simple shear under constant normal stress, one entry per step (row 0 = initial).

    time (s); shear_strain γ = 2ε_xy; shear_stress τ = σ_xy (Pa); stress_ratio
    τ/σn; normal_strain ε_yy (tension positive: > 0 is dilation of the layer);
    volume_strain tr ε = ε_yy (dilation positive); gamma_p γ^p; alpha, Lambda,
    chi the state after the step (χ NaN for models without it); hardening_modulus
    h (Pa) of that state; strain, stress the 3×3 tensors (tension positive);
    history the final history.
    """

    time: np.ndarray
    shear_strain: np.ndarray
    shear_stress: np.ndarray
    stress_ratio: np.ndarray
    normal_strain: np.ndarray
    volume_strain: np.ndarray
    gamma_p: np.ndarray
    alpha: np.ndarray
    Lambda: np.ndarray
    chi: np.ndarray
    hardening_modulus: np.ndarray
    strain: np.ndarray
    stress: np.ndarray
    history: dict = field(repr=False)


@dataclass
class RelaxationResult:
    """Stress relaxation at fixed total strain, one entry per step (row 0 = trial state).

    time (s); stress (3×3, Pa, tension positive); overstress f of the cone
    (Pa; row 0 is f of the elastic trial stress at the start); gamma_p γ^p;
    plastic_strain_rate dγ/dt (1/s; row 0 is 0); history the final history.
    """

    time: np.ndarray
    stress: np.ndarray
    overstress: np.ndarray
    gamma_p: np.ndarray
    plastic_strain_rate: np.ndarray
    history: dict = field(repr=False)


# --------------------------------------------------------------------------- paths
def drained_triaxial(material, confining_pressure, axial_strain, steps, strain_rate,
                     tol=TOL) -> TriaxialResult:
    """Drained (constant cell pressure) triaxial test, axial direction z.

    confining_pressure p0 (Pa, > 0 compression): lateral stresses σ_xx = σ_yy =
    −p0 held constant, initial stress σ0 = −p0 I.  axial_strain: final ε_zz in
    the code convention (tension positive: **negative for compression**),
    reached linearly in ``steps`` equal steps.  strain_rate: |dε_zz/dt| (1/s,
    > 0), fixing the time step Δt = |axial_strain| / (steps · strain_rate).
    The unknown ε_xx = ε_yy of each step is solved for.  Returned series are
    compression positive (axial) / dilation positive (volume), see
    :class:`TriaxialResult`.  The material starts virgin; tol: tolerance on
    σ_xx = σ_yy = −p0 relative to p0.
    """
    p0 = float(confining_pressure)
    if strain_rate <= 0 or steps < 1:
        raise ValueError("strain_rate must be > 0 and steps >= 1")
    dt = abs(axial_strain) / (steps * strain_rate)
    sigma0 = -p0 * np.eye(3)
    eps_known = np.zeros((steps + 1, 3, 3))
    eps_known[:, 2, 2] = np.linspace(0.0, axial_strain, steps + 1)

    def fill(e, u):
        e = e.copy()
        e[0, 0] = e[1, 1] = u[0]
        return e

    strain, stress, gp, al, La, _, hm, hist = _run_path(
        material, sigma0, eps_known, fill, lambda s: [0.5 * (s[0, 0] + s[1, 1]) + p0], 1,
        dt, max(p0, 1.0), tol)
    return TriaxialResult(
        time=dt * np.arange(steps + 1), axial_strain=-strain[:, 2, 2],
        axial_stress=-stress[:, 2, 2],
        deviator=0.5 * (stress[:, 0, 0] + stress[:, 1, 1]) - stress[:, 2, 2],
        volume_strain=np.trace(strain, axis1=1, axis2=2), lateral_strain=strain[:, 0, 0],
        gamma_p=gp, alpha=al, Lambda=La, hardening_modulus=hm, strain=strain, stress=stress,
        history=hist)


def simple_shear(material, normal_stress, shear_strain, steps, strain_rate,
                 tol=TOL) -> ShearResult:
    """Simple shear under constant normal stress (seed nikolaevskii-1975, §5).

    x is the shear direction, y the normal of the sheared layer: ε_xx = ε_zz =
    ε_xz = ε_yz = 0, ε_xy = γ/2 prescribed (γ from 0 to ``shear_strain``
    linearly in ``steps`` steps), the normal stress σ_yy = −σn held constant
    with σn = ``normal_stress`` (Pa, > 0 compression); the initial stress is
    isotropic, σ0 = −σn I.  The unknown of each step is ε_yy.  strain_rate:
    dγ/dt (1/s, > 0), Δt = |shear_strain| / (steps · strain_rate).  The
    material starts virgin; tol: tolerance on σ_yy = −σn relative to σn.
    See :class:`ShearResult` for the returned series.
    """
    sn = float(normal_stress)
    if strain_rate <= 0 or steps < 1:
        raise ValueError("strain_rate must be > 0 and steps >= 1")
    dt = abs(shear_strain) / (steps * strain_rate)
    sigma0 = -sn * np.eye(3)
    eps_known = np.zeros((steps + 1, 3, 3))
    g = np.linspace(0.0, shear_strain, steps + 1)
    eps_known[:, 0, 1] = eps_known[:, 1, 0] = g / 2

    def fill(e, u):
        e = e.copy()
        e[1, 1] = u[0]
        return e

    strain, stress, gp, al, La, chi, hm, hist = _run_path(
        material, sigma0, eps_known, fill, lambda s: [s[1, 1] + sn], 1, dt, max(sn, 1.0),
        tol)
    tau = stress[:, 0, 1]
    return ShearResult(
        time=dt * np.arange(steps + 1), shear_strain=g, shear_stress=tau, stress_ratio=tau / sn,
        normal_strain=strain[:, 1, 1], volume_strain=np.trace(strain, axis1=1, axis2=2),
        gamma_p=gp, alpha=al, Lambda=La, chi=chi, hardening_modulus=hm, strain=strain,
        stress=stress, history=hist)


def relaxation(material, sigma0, eps, history, dt, steps) -> RelaxationResult:
    """Hold the total strain ``eps`` (3×3) fixed and step in time (Perzyna relaxation).

    sigma0: initial stress of the update (Pa, tension positive), so the stress
    is σ0 + C:(ε − ε^p); history: the starting history (None: zero); dt: step
    (s).  A trial state σ0 + C:(ε − ε^p_0) outside the cone relaxes towards it.
    """
    hist = _copy_history(history if history is not None else _initial_history(material))
    sigma0, eps = np.asarray(sigma0, dtype=float), np.asarray(eps, dtype=float)
    n = steps + 1
    stress, f, gp, rate = np.zeros((n, 3, 3)), np.zeros(n), np.zeros(n), np.zeros(n)
    stress[0] = sigma0 + _hooke(material, eps - hist["eps_p"])
    alpha, _ = material.friction_and_dilatancy(hist["eps_p"], hist["gamma_p"], NUMPY)
    f[0] = drucker_prager_yield(stress[0], alpha, material.adhesion(hist["gamma_p"], NUMPY))
    gp[0] = float(hist["gamma_p"])
    for k in range(1, n):
        out = material.update(eps, sigma0, hist, dt, ops=NUMPY)
        _check_multiplier(material, hist, out["history"], dt)
        hist = _copy_history(out["history"])
        stress[k] = out["sigma"]
        f[k] = out["fields"]["overstress"]
        gp[k] = float(hist["gamma_p"])
        rate[k] = out["fields"]["plastic_strain_rate"]
    return RelaxationResult(time=dt * np.arange(n), stress=stress, overstress=f, gamma_p=gp,
                            plastic_strain_rate=rate, history=hist)
