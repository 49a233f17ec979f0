"""Closed-form results used to check the solver: plane-strain angles of the Nikolaevskii medium,
predicted shear-band inclinations, the triaxial Coulomb peak, the Harris hopper field, Janssen.

Conventions: stress **tension positive**, ``sigma_m = tr(sigma)/3`` (the pressure is
``p = -sigma_m``); ``tau = sqrt(J2)``, ``J2 = s:s/2`` (the seed's ``tau_N`` has
``(2/sqrt(3)) tau_N = sqrt(J2)``); angles in **degrees** at the public API; a plane band's
inclination is the acute angle to the **least compressive** principal stress direction:
Coulomb 45 + phi/2, Roscoe 45 + psi/2, Arthur 45 + (phi + psi)/4.

Nikolaevskii's medium (seed "Strain and work-hardening in a Coulomb-type granular medium"):
yield (1.1) ``sqrt(J2) + alpha*sigma_m - alpha*H = 0`` and flow (1.3)
``d eps_p ~ s/(2 sqrt(J2)) + (Lambda/3) I``: a Drucker-Prager cone with Rudnicki-Rice
``mu = alpha``, ``beta = Lambda``; in plane strain (``d eps_p_33 = 0``) Mohr-Coulomb with the
friction angle (2.2) and dilatancy angle (2.4).

Derivation and design notes: docs/closed_forms.md.
"""

from __future__ import annotations

import math

import numpy as np

__all__ = [
    "plane_strain_friction_angle",
    "plane_strain_dilatancy_angle",
    "nikolaevskii_parameters_from_angles",
    "plane_strain_stress_state_parameter",
    "coulomb_inclination",
    "roscoe_inclination",
    "arthur_inclination",
    "rudnicki_rice_parameter",
    "rudnicki_rice_inclination",
    "rudnicki_rice_critical_hardening",
    "stress_state_parameter",
    "triaxial_compression_cone",
    "triaxial_compression_angle",
    "triaxial_peak_axial_stress",
    "drucker_prager_triaxial_peak",
    "predicted_inclinations",
    "harris_velocity",
    "harris_density",
    "harris_density_rate",
    "harris_flow_rule_residuals",
    "harris_linear_stress",
    "harris_exponential_stress",
    "harris_fit",
    "janssen_vertical_stress",
    "janssen_fit",
]

_MAX_LAMBDA = np.sqrt(3.0) / 2.0  # Lambda at which psi reaches 90 degrees, from (2.4)


def _check_range(name, value, low, high, low_open=False, high_open=False):
    """Raise ValueError naming ``name`` unless every value lies in the range."""
    v = np.asarray(value, dtype=float)
    bad_low = v <= low if low_open else v < low
    bad_high = v >= high if high_open else v > high
    if np.any(bad_low | bad_high) or np.any(~np.isfinite(v)):
        lo, hi = ("(" if low_open else "["), (")" if high_open else "]")
        raise ValueError(f"{name}={value!r} outside the valid range {lo}{low:g}, {high:g}{hi}")
    return v


# --------------------------------------------------------------------------- seed (2.2), (2.4)
def plane_strain_friction_angle(alpha, Lambda):
    """Plane-strain friction angle phi [deg] of Nikolaevskii's cone, seed eq. (2.2).

    ``sin(phi) = alpha*sqrt(3*(3 - Lambda**2)) / (3 - alpha*Lambda)``.

    ``alpha`` is the (dimensionless) internal-friction coefficient of yield
    (1.1), ``Lambda`` the dilatancy rate of (1.3), ``|Lambda| <= sqrt(3)/2``.
    Raises ValueError if ``sin(phi)`` falls outside [0, 1].
    """
    lam = _check_range("Lambda", Lambda, -_MAX_LAMBDA, _MAX_LAMBDA)
    a = np.asarray(alpha, dtype=float)
    sin_phi = a * np.sqrt(3.0 * (3.0 - lam**2)) / (3.0 - a * lam)
    _check_range("sin(phi) from (2.2)", sin_phi, 0.0, 1.0)
    return np.degrees(np.arcsin(sin_phi))


def plane_strain_dilatancy_angle(Lambda):
    """Plane-strain dilatancy angle psi [deg], seed eq. (2.4).

    ``sin(psi) = Lambda*sqrt(3/(3 - Lambda**2))``; ``|Lambda| <= sqrt(3)/2``
    (``Lambda < 0``, contractancy, gives ``psi < 0``).  ``Lambda = 0`` gives 0.
    """
    lam = _check_range("Lambda", Lambda, -_MAX_LAMBDA, _MAX_LAMBDA)
    sin_psi = np.clip(lam * np.sqrt(3.0 / (3.0 - lam**2)), -1.0, 1.0)
    return np.degrees(np.arcsin(sin_psi))


def nikolaevskii_parameters_from_angles(phi_deg, psi_deg):
    """Inverse of (2.2), (2.4): plane-strain angles [deg] -> ``(alpha, Lambda)``.

    ``Lambda = sqrt(3) sin(psi) / sqrt(3 + sin(psi)**2)`` (2.4 inverted), then
    (2.2), linear in alpha: ``alpha = 3 sin(phi) / (sqrt(3(3 - Lambda**2)) + Lambda sin(phi))``.
    Valid ranges: ``0 < phi < 90`` and ``-phi <= psi <= phi`` (ValueError otherwise); a
    negative psi is a contracting (loose) state, Lambda < 0, as (4.3) gives for alpha < alpha*.
    The same pair is the Rudnicki-Rice ``(mu, beta)``.
    """
    phi = _check_range("phi_deg", phi_deg, 0.0, 90.0, low_open=True, high_open=True)
    psi = _check_range("psi_deg", psi_deg, -90.0, 90.0, low_open=True, high_open=True)
    if np.any(np.abs(psi) > phi):
        raise ValueError(f"psi_deg={psi_deg!r} must lie in [-phi_deg, phi_deg] with "
                         f"phi_deg={phi_deg!r}")
    sphi, spsi = np.sin(np.radians(phi)), np.sin(np.radians(psi))
    Lambda = np.sqrt(3.0) * spsi / np.sqrt(3.0 + spsi**2)
    alpha = 3.0 * sphi / (np.sqrt(3.0 * (3.0 - Lambda**2)) + Lambda * sphi)
    return alpha, Lambda


def plane_strain_stress_state_parameter(beta):
    """Rudnicki-Rice ``N = s_II/tau`` of fully developed plane-strain plastic flow.

    With ``d eps_p_33 = 0`` the flow rule (1.3) gives ``s_33 = -(2 beta/3) tau``,
    the intermediate principal deviatoric stress for ``|beta| < sqrt(3)/2``, so
    ``N = -2 beta/3`` (0 for isochoric flow).  Elastic out-of-plane strain rates
    are neglected: an FE stress state may differ, measure it with
    :func:`stress_state_parameter`.
    """
    b = _check_range("beta", beta, -_MAX_LAMBDA, _MAX_LAMBDA, True, True)
    return -2.0 * b / 3.0


# --------------------------------------------------------------------------- classical angles
def coulomb_inclination(phi_deg):
    """Coulomb band inclination [deg] to the least compressive direction: 45 + phi/2."""
    return 45.0 + 0.5 * np.asarray(phi_deg, dtype=float)


def roscoe_inclination(psi_deg):
    """Roscoe band inclination [deg] to the least compressive direction: 45 + psi/2."""
    return 45.0 + 0.5 * np.asarray(psi_deg, dtype=float)


def arthur_inclination(phi_deg, psi_deg):
    """Arthur band inclination [deg] to the least compressive direction: 45 + (phi + psi)/4."""
    return 45.0 + 0.25 * (np.asarray(phi_deg, dtype=float) + np.asarray(psi_deg, dtype=float))


# --------------------------------------------------------------------------- Rudnicki & Rice (1975)
def rudnicki_rice_parameter(mu, beta, N, nu):
    """Unclipped ``a = sin(2 theta - 90 deg)`` of the Rudnicki-Rice band orientation.

    ``a = [(2/3)(1 + nu)(beta + mu) - N (1 - 2 nu)] / sqrt(4 - 3 N**2)``

    for the yield ``f = sqrt(J2) + mu sigma_m`` (tension positive), flow
    potential ``g = sqrt(J2) + beta sigma_m``, Poisson ratio ``nu`` and
    ``N = s_II/sqrt(J2)`` in ``[-1/sqrt(3), 1/sqrt(3)]``.  (Derived from, and
    checked against, the numerical bifurcation analysis in
    ``tests/unit/test_analytic.py``: there is no ``(1 - nu)`` in the denominator.)
    """
    N = _check_range("N", N, -1.0 / np.sqrt(3.0) - 1e-12, 1.0 / np.sqrt(3.0) + 1e-12)
    nu = _check_range("nu", nu, -1.0, 0.5, low_open=True)
    num = ((2.0 / 3.0) * (1.0 + nu) * (np.asarray(beta, float) + np.asarray(mu, float))
           - N * (1.0 - 2.0 * nu))
    return num / np.sqrt(np.maximum(4.0 - 3.0 * N**2, 0.0))


def rudnicki_rice_inclination(mu, beta, N, nu):
    """Rudnicki-Rice (1975) band inclination [deg] to the least compressive direction.

    ``theta = 45 deg + (1/2) arcsin(a)``, ``a`` from :func:`rudnicki_rice_parameter`.
    ``theta`` is the angle between the band *normal* and the most compressive
    principal direction, which equals the angle between the band *plane* and
    the least compressive direction (the project convention); the normal lies
    in the plane of those two axes.  Example: ``mu = 0.5, beta = 0, N = 0,
    nu = 0.3`` gives 51.26 deg (Coulomb 60, Arthur 52.5 for phi = 30, psi = 0).

    When ``|a| > 1`` the critical normal is a principal axis: ``a`` is clipped
    to [-1, 1], giving 90 deg (band normal along the least compressive axis)
    for ``a > 1`` and 0 deg for ``a < -1``.
    """
    a = np.clip(rudnicki_rice_parameter(mu, beta, N, nu), -1.0, 1.0)
    return 45.0 + 0.5 * np.degrees(np.arcsin(a))


def rudnicki_rice_critical_hardening(mu, beta, N, nu):
    """Largest hardening modulus ``h_crit/G`` at which a band can form (G = shear modulus).

    For ``|a| <= 1``: ``h/G = (1+nu)/(9(1-nu)) (beta-mu)**2 - (1+nu)/2 (N + (beta+mu)/3)**2``
    (Rudnicki & Rice 1975).  When ``a`` is clipped the critical normal is the
    principal axis and the value drops by ``(4 - 3 N**2)(a - a_clipped)**2 / (8 (1 - nu))``.
    ``h`` is the plastic modulus of the rate law ``P:d sigma = h d gamma_p``
    with ``d eps_p = Q d gamma_p``, ``P = df/d sigma``, ``Q = dg/d sigma``.
    """
    a = rudnicki_rice_parameter(mu, beta, N, nu)
    mu, beta, N, nu = (np.asarray(v, dtype=float) for v in (mu, beta, N, nu))
    h_free = ((1.0 + nu) / (9.0 * (1.0 - nu)) * (beta - mu) ** 2
              - 0.5 * (1.0 + nu) * (N + (beta + mu) / 3.0) ** 2)
    return h_free - (4.0 - 3.0 * N**2) * (a - np.clip(a, -1.0, 1.0)) ** 2 / (8.0 * (1.0 - nu))


def stress_state_parameter(sigma):
    """Rudnicki-Rice ``N = s_II/sqrt(J2)`` of a stress tensor (shape (3,3) or (..., 3, 3)).

    ``s_II`` is the intermediate principal value of the deviator, so
    ``-1/sqrt(3) <= N <= 1/sqrt(3)``.  With tension positive: axisymmetric
    compression (``sigma_1 = sigma_2 > sigma_3``) gives ``N = +1/sqrt(3)``,
    axisymmetric extension ``-1/sqrt(3)``, pure shear plus pressure 0, and
    fully plastic plane strain ``-2 beta/3`` (see
    :func:`plane_strain_stress_state_parameter`).  NaN where ``J2 = 0``.
    """
    sigma = np.asarray(sigma, dtype=float)
    if sigma.shape[-2:] != (3, 3):
        raise ValueError(f"sigma must have shape (..., 3, 3), got {sigma.shape}")
    sym = 0.5 * (sigma + np.swapaxes(sigma, -1, -2))
    s = np.linalg.eigvalsh(sym)  # ascending
    s = s - s.mean(axis=-1, keepdims=True)
    tau = np.sqrt(0.5 * np.sum(s**2, axis=-1))
    with np.errstate(invalid="ignore", divide="ignore"):
        N = np.where(tau > 0.0, s[..., 1] / tau, np.nan)
    return N[()] if N.ndim == 0 else N


def predicted_inclinations(phi_deg, psi_deg, mu=None, beta=None, N=None, nu=0.3):
    """Band inclinations [deg] to the least compressive direction, as a dict.

    Keys ``"coulomb"``, ``"roscoe"``, ``"arthur"``, ``"rudnicki_rice"``.
    ``mu``/``beta`` default to Nikolaevskii's ``(alpha, Lambda)`` of the
    plane-strain angles (inverse of (2.2), (2.4)); ``N`` defaults to the fully
    plastic plane-strain value ``-2 beta/3``; ``nu`` is Poisson's ratio.
    """
    if mu is None or beta is None:
        alpha, Lambda = nikolaevskii_parameters_from_angles(phi_deg, psi_deg)
        mu = alpha if mu is None else mu
        beta = Lambda if beta is None else beta
    if N is None:
        N = plane_strain_stress_state_parameter(beta)
    return {
        "coulomb": float(coulomb_inclination(phi_deg)),
        "roscoe": float(roscoe_inclination(psi_deg)),
        "arthur": float(arthur_inclination(phi_deg, psi_deg)),
        "rudnicki_rice": float(rudnicki_rice_inclination(mu, beta, N, nu)),
    }


# --------------------------------------------------------------------------- triaxial compression
def triaxial_compression_cone(angle_deg):
    """Drucker–Prager coefficient matching Mohr–Coulomb on the compression meridian.

    For the cone √J2 + α(σ_m − H) (tension positive) to coincide with the
    Mohr–Coulomb criterion of friction angle φ in triaxial compression
    (σ1 = σ2 = −R lateral, σ3 = −Z axial): α = 2√3 sin φ/(3 − sin φ), with the
    adhesion H = c cot φ.  The same map takes a dilatancy angle ψ to Λ.
    """
    s = np.sin(np.radians(_check_range("angle_deg", angle_deg, 0.0, 90.0, False, True)))
    return 2.0 * np.sqrt(3.0) * s / (3.0 - s)


def triaxial_compression_angle(alpha):
    """Inverse of :func:`triaxial_compression_cone`: sin φ = 3α/(2√3 + α), degrees."""
    a = np.asarray(alpha, dtype=float)
    return np.degrees(np.arcsin(3.0 * a / (2.0 * np.sqrt(3.0) + a)))


def triaxial_peak_axial_stress(confining_pressure, phi_deg, cohesion=0.0):
    """Z = (R(1 + sin φ) + 2c cos φ)/(1 − sin φ): Coulomb peak in triaxial compression
    (seed double-shearing (6.5)); R the confining pressure, Z the axial pressure
    (both compression positive, Pa)."""
    s = np.sin(np.radians(phi_deg))
    return (confining_pressure * (1 + s) + 2 * cohesion * np.cos(np.radians(phi_deg))) / (1 - s)


def drucker_prager_triaxial_peak(confining_pressure, alpha, H=0.0):
    """Axial pressure Z at which the cone √J2 + α(σ_m − H) = 0 is reached in triaxial
    compression from σ_lat = −R: Δ = Z − R = α(R + H)/(1/√3 − α/3)."""
    return confining_pressure + alpha * (confining_pressure + H) / (1 / np.sqrt(3.0) - alpha / 3.0)



# --- Harris: hopper flow near the free surface ------------------------------
# Seed ``harris-hopper-flow-model``, §2.  Plane flow, x1 horizontal (distance
# from the hopper's centre line), x2 vertical upward, origin at the centre of
# the initial free surface; stress tension positive; angles in degrees.  The
# microscopic slip direction is vertical (χ = −π/2, θ = −π/2 − ν) in the
# yielding regions beside the centre line, the flow there a dilatant shear.

def harris_velocity(x1, x2, k, A, nu_deg):
    """(v1, v2) of (14)–(15): v1 = 0, v2 = −k(|x1| − x2 tan ν) + A (m/s).

    k (1/s) > 0 the shear magnitude, A (m/s) the constant set by the exit
    conditions, ν the angle of dilatancy; |x1| makes the flow beside the
    centre line the mirror image of the flow in x1 > 0 (seed, after (15)).
    """
    x1, x2 = np.asarray(x1, float), np.asarray(x2, float)
    tn = np.tan(np.radians(nu_deg))
    return np.zeros_like(x1 + x2), -k * (np.abs(x1) - x2 * tn) + A


def harris_density(t, rho0, k, nu_deg):
    """ρ = ρ0 exp(−k t tan ν) (kg/m³): uniform in space, exponential in time (§2, last result)."""
    return rho0 * np.exp(-k * np.asarray(t, float) * np.tan(np.radians(nu_deg)))


def harris_density_rate(k, nu_deg):
    """ρ̇/ρ = −k tan ν (1/s) of the Harris flow: minus its dilatation rate ∂v2/∂x2."""
    return -k * float(np.tan(np.radians(nu_deg)))


def harris_flow_rule_residuals(d11, d22, d12, s12, theta_dot, theta, nu):
    """Residuals of the flow rule (1), (2), (3) (1/s); θ, ν in radians.

    d the deformation rate, s12 = (∂v1/∂x2 − ∂v2/∂x1)/2 the spin, θ̇ the
    material rate of the macroscopic slip direction θ.
    """
    a = 2 * theta + nu
    shear = -(d11 - d22) * np.sin(a) + 2 * d12 * np.cos(a)
    r1 = d11 + d22 - np.sin(nu) * shear
    r2 = (d11 - d22) * np.cos(a) + 2 * d12 * np.sin(a)
    r3 = 2 * (s12 + theta_dot) - np.cos(nu) * shear
    return r1, r2, r3


def harris_linear_stress(x1, x2, B, h, phi_deg, nu_deg, rho, g):
    """(σ11, σ12, σ22) of the linear field, case (a) (Pa), with the free surface x2 = x1 T − h.

    T = tan(φ + ν), ζ = x2 − T x1 + h:  σ11 = B ζ, σ12 = σ11 T, σ22 = σ11 T² + ρ g ζ
    (B in Pa/m).  This is the seed's field with C = Bh; the seed writes the gravity
    term as ρ g (x2 − T x1), which leaves the traction −ρ g h cos η on the descended
    surface; measuring it from that surface (+ρ g h, a constant that equilibrium and
    the yield condition do not see) makes the surface traction free as the seed states.
    """
    T = np.tan(np.radians(phi_deg + nu_deg))
    zeta = np.asarray(x2, float) - T * np.asarray(x1, float) + h
    s11 = B * zeta
    return s11, s11 * T, s11 * T**2 + rho * g * zeta


def harris_exponential_stress(x1, x2, a, b, k, phi_deg, nu_deg, rho, g):
    """(σ11, σ12, σ22) of the exponential field, case (b) (Pa), free surface x2 = x1 T.

    ζ = x2 − T x1: σ11 = a + b exp(k ζ), σ12 = σ11 T, σ22 = σ11 T² + ρ g ζ
    (a, b in Pa, k in 1/m); b = −a makes the free surface stress free.
    """
    T = np.tan(np.radians(phi_deg + nu_deg))
    zeta = np.asarray(x2, float) - T * np.asarray(x1, float)
    s11 = a + b * np.exp(k * zeta)
    return s11, s11 * T, s11 * T**2 + rho * g * zeta


def harris_fit(x1, x2, v1, v2, nu_deg):
    """Least-squares fit of (15), v2 = −k(|x1| − x2 tan ν) + A, to velocities (m, m/s) at fixed ν
    (|x1|: the mirror image beside the centre line, as :func:`harris_velocity`; on a half section
    x1 ≥ 0 it is the seed's x1).

    Returns ``k`` (1/s), ``A`` (m/s), ``r2`` (coefficient of determination),
    ``rel_rms`` (rms misfit over the rms of v2), ``v1_ratio`` (max |v1| over
    max |v2|: (14) says 0), ``nu_deg`` and ``points``.
    """
    x1, x2, v1, v2 = (np.asarray(a, float).ravel() for a in (x1, x2, v1, v2))
    tn = np.tan(np.radians(nu_deg))
    M = np.column_stack([-(np.abs(x1) - x2 * tn), np.ones_like(x1)])
    (k, A), *_ = np.linalg.lstsq(M, v2, rcond=None)
    res = v2 - M @ np.array([k, A])
    ss_tot = float(np.sum((v2 - v2.mean()) ** 2))
    rms_v = float(np.sqrt(np.mean(v2**2))) if v2.size else 0.0
    return {"k": float(k), "A": float(A), "nu_deg": float(nu_deg), "points": int(v2.size),
            "r2": 1.0 - float(np.sum(res**2)) / ss_tot if ss_tot > 0 else None,
            "rel_rms": float(np.sqrt(np.mean(res**2))) / rms_v if rms_v > 0 else None,
            "v1_ratio": (float(np.max(np.abs(v1)) / np.max(np.abs(v2)))
                         if v2.size and np.max(np.abs(v2)) > 0 else None)}


# --- Janssen: vertical stress in a bin with frictional walls ----------------

def janssen_vertical_stress(z, unit_weight, hydraulic_radius, mu_w, K, surcharge=0.0):
    """σ_v(z) = γ R_h/(μ_w K) (1 − exp(−μ_w K z/R_h)) + q0 exp(−μ_w K z/R_h) (Pa, compression
    positive).

    z depth below the top surface (m), γ = ρ g (N/m³), R_h the hydraulic
    radius (area over wall perimeter: B/2 for a plane bin of width B, D/4 for
    a circular bin of diameter D), μ_w = tan φ_w, K = σ_h/σ_v, q0 the surcharge on
    the top surface (Pa; 0: a free surface).  Slice equilibrium with fully mobilized
    wall friction, dσ_v/dz = γ − μ_w K σ_v/R_h, σ_v(0) = q0; σ_v → q0 + γ z as μ_w → 0.
    """
    z = np.asarray(z, float)
    c = mu_w * K / hydraulic_radius
    if c == 0:
        return surcharge + unit_weight * z
    return unit_weight / c * -np.expm1(-c * z) + surcharge * np.exp(-c * z)


JANSSEN_K_SEARCH = (1e-4, 5.0)
"""The interval (of K = σ_h/σ_v) that :func:`janssen_fit` searches."""


def janssen_fit(z, sigma_v, unit_weight, hydraulic_radius, mu_w):
    """Fit K of :func:`janssen_vertical_stress` to a profile (z m, σ_v Pa compression positive,
    γ N/m³, R_h m, μ_w = tan φ_w).

    Returns ``K``, ``rel_rms`` (the rms misfit over the largest |σ_v|), ``hydraulic_radius``,
    ``mu_w``, ``saturation_stress`` γ R_h/(μ_w K) (Pa) and ``fit_note``.  K is searched on
    :data:`JANSSEN_K_SEARCH`; an optimum on a bound of it (within 1e-6 of its width: the profile
    saturates faster than K = 5 allows, or not at all, e.g. above ρ g z) is the search's edge, not
    a fitted K, and μ_w = 0 leaves the profile independent of K: then ``K`` and
    ``saturation_stress`` are None and ``fit_note`` says why (None for a fit), and ``rel_rms`` is
    that of the bound (of K → 0, the hydrostatic profile, for μ_w = 0).
    """
    from scipy.optimize import minimize_scalar

    z, sv = np.asarray(z, float), np.asarray(sigma_v, float)

    def misfit(K):
        return float(np.sum(
            (janssen_vertical_stress(z, unit_weight, hydraulic_radius, mu_w, K) - sv) ** 2))

    def rel_rms(K):
        return float(np.sqrt(misfit(K) / z.size)) / float(np.max(np.abs(sv)))

    out = {"K": None, "rel_rms": None, "hydraulic_radius": hydraulic_radius, "mu_w": mu_w,
           "saturation_stress": None, "fit_note": None}
    if not mu_w > 0:
        out.update(rel_rms=rel_rms(0.0), fit_note=(
            f"mu_w = {mu_w!r}: without wall friction the Janssen profile is hydrostatic for every "
            "K, so no K is fitted"))
        return out
    lo, hi = JANSSEN_K_SEARCH
    best = minimize_scalar(misfit, bounds=(lo, hi), method="bounded", options={"xatol": 1e-10})
    K = float(best.x)
    out["rel_rms"] = rel_rms(K)
    edge = 1e-6 * (hi - lo)
    if K - lo <= edge or hi - K <= edge:
        bound = lo if K - lo <= edge else hi
        out["fit_note"] = (
            f"the misfit is least on the bound K = {bound:g} of the search interval ({lo:g}, "
            f"{hi:g}): the profile saturates {'faster' if bound == hi else 'slower'} than any K "
            "in it gives, so no K is fitted")
        return out
    out.update(K=K, saturation_stress=unit_weight * hydraulic_radius / (mu_w * K))
    return out


def jenike_conical_half_angle(delta_deg: float, phi_w_deg: float) -> float | None:
    """Jenike's mass-flow boundary of a conical hopper: the largest half-angle θc (deg, to the
    vertical) for mass flow, given the effective angle of internal friction δ and the wall friction
    angle φ_w (deg):

        θc = 90° − ½ arccos[(1 − sin δ)/(2 sin δ)] − ½ [φ_w + arcsin(sin φ_w / sin δ)].

    None when φ_w > δ (the wall is rougher than the material: no mass flow) or when
    (1 − sin δ)/(2 sin δ) > 1 (δ below 19.5°, outside the formula's range).
    """
    sd = math.sin(math.radians(delta_deg))
    sw = math.sin(math.radians(phi_w_deg))
    arg = (1.0 - sd) / (2.0 * sd) if sd > 0 else math.inf
    if sw > sd or arg > 1.0:
        return None
    return (90.0 - 0.5 * math.degrees(math.acos(arg))
            - 0.5 * (phi_w_deg + math.degrees(math.asin(sw / sd))))


JENIKE_PLANE_CHART_DELTA_40 = {10.0: 50.0, 20.0: 34.5, 30.0: 20.0}
"""Jenike's plane-flow (wedge) mass-flow boundary for an effective angle of internal friction
δ = 40°, read off his design chart (Jenike 1964, Bulletin 123): the largest half-angle θ_p (deg,
to the vertical) for mass flow at the wall friction angles φ_w = 10°, 20°, 30°.  Chart values,
not a closed form: the plane-flow boundary has none."""


def jenike_plane_half_angle(delta_deg: float, phi_w_deg: float, tolerance_deg: float = 2.0):
    """The chart boundary :data:`JENIKE_PLANE_CHART_DELTA_40` at φ_w (deg), linearly interpolated
    between the chart's φ_w; None unless δ is within ``tolerance_deg`` of 40° and φ_w within
    10°–30° (outside the values read off the chart)."""
    if not abs(delta_deg - 40.0) <= tolerance_deg:   # (also for a NaN δ)
        return None
    w = sorted(JENIKE_PLANE_CHART_DELTA_40)
    if not w[0] <= phi_w_deg <= w[-1]:
        return None
    return float(np.interp(phi_w_deg, w, [JENIKE_PLANE_CHART_DELTA_40[k] for k in w]))
