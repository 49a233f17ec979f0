"""Non-dilatant double-shearing law at a material point, its homogeneous paths and its
shear-band predictions (seed "Double-shearing theory applied to instability and strain
localization in granular materials").

Conventions: stress **tension positive**; the pressures ``p`` (2.2), ``P`` (§3), ``X`` (§4),
``Z = -sigma_zz`` (§4, §6) and ``R`` (§6) are **positive in compression**; ``q >= 0`` is the
maximum in-plane shear stress (2.2).  Plane strain in (x, z), stress vectors
``(sigma_xx, sigma_zz, sigma_xz)``; axial symmetry in (r, z),
``(sigma_rr, sigma_zz, sigma_rz, sigma_thth)``; ``L = [[du/dx, du/dz], [dw/dx, dw/dz]]``.
``psi`` (2.3) is the angle from the x (r) axis to the least compressive in-plane principal
direction.  **All angles at the public API are in degrees.**  A plane band is reported by its
inclination to the least compressive direction (45 + phi/2), a conical band by its semi-angle
about the axis (45 - phi/2); the seed's ``delta`` (3.27) is the angle of the band normal.

The law: double shearing (2.20) with the Jaumann rate (2.29) and the yield condition
``q = p sin(phi) + c cos(phi)`` (2.5) is the hypoplastic form (2.36)-(2.37) (plane strain) and
(5.19) (axial symmetry), linear in ``(L, pdot)``; ``pdot`` is free (rigid-perfectly-plastic) and
set on a path by a held stress component (:func:`integrate_path` ``hold=``).  The printed
(2.36), (5.19), (6.6), (4.9)/(4.10), (6.7) and (2.7) are used corrected.

Derivation and design notes: docs/closed_forms.md.
"""

from __future__ import annotations

import dataclasses
from typing import Callable, Optional, Union

import numpy as np
from scipy.integrate import solve_ivp

__all__ = [
    "stress_from_invariants",
    "stress_invariants",
    "jaumann_rate_plane",
    "jaumann_rate_axisymmetric",
    "material_rate",
    "PathResult",
    "integrate_path",
    "simple_shear",
    "pure_shear",
    "cylinder_compression",
    "simple_shear_initial_stress",
    "simple_shear_steady_psi_deg",
    "simple_shear_steady_stress",
    "simple_shear_growth_rate",
    "simple_shear_tan_psi",
    "simple_shear_psi_deg",
    "simple_shear_stress",
    "pure_shear_initial_stress",
    "pure_shear_steady_Z",
    "pure_shear_growth_rate",
    "pure_shear_tan_psi",
    "pure_shear_q",
    "pure_shear_Z",
    "pure_shear_Z_limit",
    "cylinder_steady_Z",
    "cylinder_tan_psi",
    "cylinder_Z",
    "cylinder_Z_limit",
    "band_normal_angles",
    "band_line_angles",
    "critical_surface_angles",
    "plane_band_inclination",
    "conical_band_normal_angles",
    "conical_band_semi_angle",
    "bifurcation_determinant",
]

ArrayLike = Union[float, np.ndarray]


# --------------------------------------------------------------------------- helpers
def _sin_phi(phi_deg) -> float:
    phi = float(phi_deg)
    if not (0.0 < phi < 90.0) or not np.isfinite(phi):
        raise ValueError(f"phi_deg={phi_deg!r} outside the valid range (0, 90)")
    return float(np.sin(np.radians(phi)))


def _phi_rad(phi_deg):
    phi = np.asarray(phi_deg, dtype=float)
    if np.any(~np.isfinite(phi)) or np.any(phi <= 0.0) or np.any(phi >= 90.0):
        raise ValueError(f"phi_deg={phi_deg!r} outside the valid range (0, 90)")
    return np.radians(phi)


def _as_L(L) -> np.ndarray:
    L = np.asarray(L, dtype=float)
    if L.shape != (2, 2):
        raise ValueError(f"velocity gradient L must have shape (2, 2), got {L.shape}")
    return L


# --------------------------------------------------------------------------- stress parametrisation
def stress_from_invariants(p, q, psi_deg):
    """``(sigma_xx, sigma_zz, sigma_xz)`` from ``(p, q, psi)``, seed (2.4).

    ``sigma_xx = -p + q cos 2psi``, ``sigma_zz = -p - q cos 2psi``,
    ``sigma_xz = q sin 2psi`` (tension positive, p positive in compression).
    """
    two_psi = 2.0 * np.radians(np.asarray(psi_deg, dtype=float))
    p, q = np.asarray(p, dtype=float), np.asarray(q, dtype=float)
    return -p + q * np.cos(two_psi), -p - q * np.cos(two_psi), q * np.sin(two_psi)


def stress_invariants(sigma_xx, sigma_zz, sigma_xz):
    """``(p, q, psi_deg)`` of an in-plane stress, seed (2.2)-(2.3).

    ``psi_deg`` is in (-90, 90]: the angle of the least compressive principal
    direction to the x axis.
    """
    sxx, szz, sxz = (np.asarray(v, dtype=float) for v in (sigma_xx, sigma_zz, sigma_xz))
    p = -0.5 * (sxx + szz)
    q = np.sqrt(0.25 * (sxx - szz) ** 2 + sxz**2)
    psi = 0.5 * np.degrees(np.arctan2(2.0 * sxz, sxx - szz))
    return p, q, psi


# --------------------------------------------------------------------------- the law
def _inplane_jaumann(sxx, szz, sxz, L, sin_phi, pdot):
    """Core of (2.36)-(2.37) / (5.19) on the in-plane block (corrected forms)."""
    q = np.sqrt(0.25 * (sxx - szz) ** 2 + sxz**2)
    if not q > 0.0:
        raise ValueError("q = 0: the double-shearing law needs a stress on the yield "
                         "surface with q > 0 (psi undefined)")
    dd = L[0, 0] - L[1, 1]                      # d_xx - d_zz
    dxz = 0.5 * (L[0, 1] + L[1, 0])             # d_xz (2.24)
    cos2, sin2 = (sxx - szz) / (2.0 * q), sxz / q
    work = dd * cos2 + 2.0 * dxz * sin2         # {(d_xx - d_zz) cos 2psi + 2 d_xz sin 2psi}
    qdot = pdot * sin_phi                       # consistency with (2.5)
    factor = work / sin_phi + qdot / q          # (2.36) with 1/sin(phi), not 1/(q sin(phi))
    diff = -2.0 * q * dd / sin_phi + factor * (sxx - szz)
    jxz = -2.0 * q * dxz / sin_phi + factor * sxz
    return 0.5 * diff - pdot, -0.5 * diff - pdot, jxz, qdot


def jaumann_rate_plane(sigma, L, phi_deg, pdot=0.0) -> np.ndarray:
    """Jaumann stress rate of the plane-strain double-shearing law, seed (2.36)-(2.37).

    ``sigma = (sigma_xx, sigma_zz, sigma_xz)`` (tension positive) on the yield
    surface (2.5) with q > 0; ``L`` the 2x2 velocity gradient (isochoric,
    ``tr L = 0``, (2.18)); ``phi_deg`` the angle of internal friction;
    ``pdot`` the rate of the in-plane pressure p (compression positive), which
    the law leaves free (the cohesion c does not enter the rate law).

    Returns ``(J_xx, J_zz, J_xz)``, the Jaumann rate (2.29)
    ``J = sigma_dot - W sigma + sigma W``, ``W = (L - L^T)/2``.  Linear in
    ``(L, pdot)``; independent of the spin part of L.  Uses ``1/sin(phi)``
    where the seed prints ``1/(q sin(phi))`` (see docs/closed_forms.md).
    Raises ValueError if ``|tr L| > 1e-9 |L|``.
    """
    L = _as_L(L)
    if abs(np.trace(L)) > 1e-9 * max(np.abs(L).max(), 1e-300):
        raise ValueError(f"L must be isochoric in plane strain (2.18): tr L = {np.trace(L)!r}")
    sxx, szz, sxz = (float(v) for v in sigma)
    jxx, jzz, jxz, _ = _inplane_jaumann(sxx, szz, sxz, L, _sin_phi(phi_deg), float(pdot))
    return np.array([jxx, jzz, jxz])


def jaumann_rate_axisymmetric(sigma, L, phi_deg, pdot=0.0) -> np.ndarray:
    """Jaumann stress rate of the axisymmetric (Haar-von Karman) law, seed (5.19).

    ``sigma = (sigma_rr, sigma_zz, sigma_rz[, sigma_thth])``, on the yield
    surface (5.8) with ``sigma_thth = -p + q = sigma_I`` (5.6); ``L`` the 2x2
    (r, z) velocity gradient (``d_thth = v_r/r = -tr L`` by (5.10)).
    Returns ``(J_rr, J_zz, J_rz, J_thth)`` with ``J_thth = sigma_thth_dot =
    qdot - pdot`` (no spin about the axis).  (5.19) first line printed with
    ``4 q**2 sin(phi)``; ``4 q sin(phi)`` is used (docs/closed_forms.md).
    """
    L = _as_L(L)
    srr, szz, srz = (float(v) for v in list(sigma)[:3])
    jrr, jzz, jrz, qdot = _inplane_jaumann(srr, szz, srz, L, _sin_phi(phi_deg), float(pdot))
    return np.array([jrr, jzz, jrz, qdot - float(pdot)])


def material_rate(sigma, L, jaumann) -> np.ndarray:
    """Material stress rate from the Jaumann rate, inverse of (2.29)/(5.15).

    ``sigma_dot = J + W sigma - sigma W``: ``sxx_dot = J_xx + 2 omega sxz``,
    ``szz_dot = J_zz - 2 omega sxz``, ``sxz_dot = J_xz - omega (sxx - szz)``,
    ``omega = omega_xz = (L[0,1] - L[1,0])/2``.  Extra components (``thth``)
    are passed through.
    """
    L = _as_L(L)
    om = 0.5 * (L[0, 1] - L[1, 0])
    s = np.asarray(sigma, dtype=float)
    out = np.array(jaumann, dtype=float, copy=True)
    out[0] += 2.0 * om * s[2]
    out[1] -= 2.0 * om * s[2]
    out[2] -= om * (s[0] - s[1])
    return out


# --------------------------------------------------------------------------- integrator
@dataclasses.dataclass(frozen=True)
class PathResult:
    """Time series of a homogeneous path (tension-positive stresses).

    ``sigma_xx, sigma_zz, sigma_xz`` are the in-plane components ((r, z) ones
    in axial symmetry), ``sigma_thth`` the hoop stress (None in plane strain);
    ``p, q`` (2.2), ``psi_deg`` the principal-axis angle (2.3), continuous in
    time (integrated with (2.22), not wrapped to (-90, 90]); ``Z = -sigma_zz``;
    ``pdot`` the pressure rate the path required; ``work_rate = sigma : D``
    (including ``sigma_thth d_thth`` in axial symmetry); ``yield_residual =
    q - p sin(phi) - c cos(phi)``.
    """

    t: np.ndarray
    sigma_xx: np.ndarray
    sigma_zz: np.ndarray
    sigma_xz: np.ndarray
    sigma_thth: Optional[np.ndarray]
    p: np.ndarray
    q: np.ndarray
    psi_deg: np.ndarray
    pdot: np.ndarray
    work_rate: np.ndarray
    yield_residual: np.ndarray

    @property
    def Z(self) -> np.ndarray:
        """Axial (z) compressive pressure ``-sigma_zz``."""
        return -self.sigma_zz

    @property
    def tan_psi(self) -> np.ndarray:
        """``tan(psi)`` along the path."""
        return np.tan(np.radians(self.psi_deg))


_HOLD_INDEX = {"xx": 0, "rr": 0, "zz": 1, "xz": 2, "rz": 2}


def integrate_path(velocity_gradient, sigma0, t, phi_deg, *, c=0.0, geometry="plane",
                   hold: Optional[str] = None, pdot: Union[None, float, Callable] = None,
                   rtol=1e-12, atol=None, method="DOP853") -> PathResult:
    """Integrate the double-shearing law along a homogeneous path.

    ``velocity_gradient``: a 2x2 array or a callable ``t -> 2x2 array``
    (plane: ``[[du/dx, du/dz], [dw/dx, dw/dz]]``; axisymmetric: the (r, z)
    block, ``d_thth = -tr L``).  ``sigma0 = (s_xx, s_zz, s_xz)`` on the yield
    surface ``q = p sin(phi) + c cos(phi)`` (checked, relative 1e-9).
    ``t``: increasing output times, ``t[0]`` the initial time.
    ``geometry``: ``"plane"`` ((2.36)) or ``"axisymmetric"`` ((5.19); then
    ``sigma_thth = -p + q``).

    The free pressure rate is set either by ``hold`` (a component name
    ``"xx"|"zz"|"xz"`` or ``"rr"|"zz"|"rz"`` whose material rate is held zero:
    the constant normal pressure of §3, the lateral pressure of §4, the radial
    pressure of §6) or by ``pdot`` (a number or a callable of t; default 0).

    The state ``(sigma, psi)`` is integrated with ``scipy.integrate.solve_ivp``
    (``method``, ``rtol``, ``atol`` default ``1e-13 max|sigma0|`` for the
    stresses and 1e-13 for psi [rad]).
    """
    if geometry not in ("plane", "axisymmetric"):
        raise ValueError(f"geometry={geometry!r} must be 'plane' or 'axisymmetric'")
    if hold is not None and pdot is not None:
        raise ValueError("give either hold= or pdot=, not both")
    if hold is not None and hold not in _HOLD_INDEX:
        raise ValueError(f"hold={hold!r} must be one of {sorted(_HOLD_INDEX)}")
    sin_phi = _sin_phi(phi_deg)
    t = np.asarray(t, dtype=float)
    if t.ndim != 1 or t.size < 1 or np.any(np.diff(t) <= 0):
        raise ValueError("t must be a 1-D strictly increasing array")
    Lfun = (velocity_gradient if callable(velocity_gradient)
            else (lambda _t, _L=_as_L(velocity_gradient): _L))
    pfun = pdot if callable(pdot) else (lambda _t, _v=(0.0 if pdot is None else float(pdot)): _v)
    s0 = np.asarray(sigma0, dtype=float)[:3]
    p0, q0, psi0 = stress_invariants(*s0)
    scale = float(np.max(np.abs(s0)))
    res0 = q0 - p0 * sin_phi - c * np.cos(np.radians(phi_deg))
    if abs(res0) > 1e-9 * max(scale, abs(c)):
        raise ValueError(f"sigma0={tuple(s0)} is not on the yield surface (2.5): "
                         f"q - p sin(phi) - c cos(phi) = {res0:g}")
    rate_fn = jaumann_rate_plane if geometry == "plane" else jaumann_rate_axisymmetric

    def rates(tt, s):
        L = _as_L(Lfun(tt))
        if hold is None:
            pd = pfun(tt)
        else:  # material rate is affine in pdot: solve rate[i](pdot) = 0
            i = _HOLD_INDEX[hold]
            a = material_rate(s, L, rate_fn(s, L, phi_deg, 0.0))[i]
            b = material_rate(s, L, rate_fn(s, L, phi_deg, 1.0))[i] - a
            if abs(b) < 1e-12:
                raise ValueError(f"holding sigma_{hold} cannot fix pdot at this stress (singular)")
            pd = -a / b
        sd = material_rate(s, L, rate_fn(s, L, phi_deg, pd))[:3]
        return sd, pd, L

    def rhs(tt, y):
        s = y[:3]
        sd, _, _ = rates(tt, s)
        q2 = 0.25 * (s[0] - s[1]) ** 2 + s[2] ** 2
        psid = ((s[0] - s[1]) * sd[2] - s[2] * (sd[0] - sd[1])) / (4.0 * q2)   # (2.22)
        return np.concatenate([sd, [psid]])

    if atol is None:
        atol = np.array([1e-13 * scale] * 3 + [1e-13])
    y0 = np.concatenate([s0, [np.radians(psi0)]])
    if t.size == 1:
        Y = y0[:, None]
    else:
        sol = solve_ivp(rhs, (t[0], t[-1]), y0, method=method, t_eval=t, rtol=rtol, atol=atol)
        if not sol.success:
            raise RuntimeError(f"solve_ivp failed: {sol.message}")
        Y = sol.y
    sxx, szz, sxz = Y[0], Y[1], Y[2]
    p, q, _ = stress_invariants(sxx, szz, sxz)
    pd_out = np.empty_like(t)
    work = np.empty_like(t)
    for k, tk in enumerate(t):
        s = Y[:3, k]
        _, pd_out[k], L = rates(tk, s)
        D = 0.5 * (L + L.T)
        work[k] = s[0] * D[0, 0] + s[1] * D[1, 1] + 2.0 * s[2] * D[0, 1]
        if geometry == "axisymmetric":
            work[k] += (-p[k] + q[k]) * (-np.trace(L))
    sthth = (-p + q) if geometry == "axisymmetric" else None
    return PathResult(t=t, sigma_xx=sxx, sigma_zz=szz, sigma_xz=sxz, sigma_thth=sthth, p=p, q=q,
                      psi_deg=np.degrees(Y[3]), pdot=pd_out, work_rate=work,
                      yield_residual=q - p * sin_phi - c * np.cos(np.radians(phi_deg)))


# --------------------------------------------------------------------------- §3 simple shear
def simple_shear_initial_stress(P, psi_deg, phi_deg, c=0.0):
    """Stress (3.3) on the yield surface with ``sigma_zz = -P`` and angle psi."""
    s, cphi = _sin_phi(phi_deg), np.cos(np.radians(phi_deg))
    c2 = np.cos(2.0 * np.radians(psi_deg))
    den = 1.0 + s * c2
    p = (P - c * cphi * c2) / den                      # (3.2)
    q = (P * s + c * cphi) / den
    return stress_from_invariants(p, q, psi_deg)


def simple_shear(P, psi0_deg, phi_deg, t, alpha=1.0, c=0.0, **kw) -> PathResult:
    """Simple shear ``u = alpha z, w = 0`` (3.4) under constant ``sigma_zz = -P`` (§3).

    ``psi0_deg``: initial principal-axis angle; the initial stress is (3.3).
    Extra keywords go to :func:`integrate_path`.
    """
    sig0 = simple_shear_initial_stress(P, psi0_deg, phi_deg, c)
    L = np.array([[0.0, alpha], [0.0, 0.0]])
    r = integrate_path(L, sig0, t, phi_deg, c=c, hold="zz", **kw)
    return dataclasses.replace(r, psi_deg=r.psi_deg - r.psi_deg[0] + psi0_deg)


def simple_shear_steady_psi_deg(phi_deg):
    """Steady-stress angle ``psi_S = 45 + phi/2`` [deg], seed (3.6)-(3.7)."""
    _phi_rad(phi_deg)
    return 45.0 + 0.5 * np.asarray(phi_deg, dtype=float)


def simple_shear_steady_stress(P, phi_deg, c=0.0):
    """Steady stress (3.8): ``(sigma_xx, sigma_zz, sigma_xz)``.

    ``sigma_xx = -P (1 + sin^2 phi)/cos^2 phi - 2 c tan phi``, ``sigma_zz = -P``,
    ``sigma_xz = P tan phi + c``.
    """
    ph = _phi_rad(phi_deg)
    return (-P * (1.0 + np.sin(ph) ** 2) / np.cos(ph) ** 2 - 2.0 * c * np.tan(ph),
            -P + 0.0 * ph, P * np.tan(ph) + c)


def simple_shear_growth_rate(alpha, phi_deg):
    """Growth rate ``alpha cot(phi)`` of a perturbation of psi_S, seed (3.10)-(3.11)."""
    return alpha / np.tan(_phi_rad(phi_deg))


def simple_shear_tan_psi(t, psi0_deg, phi_deg, alpha=1.0):
    """``tan psi(t)`` of the time-dependent simple-shear solution, seed (3.12).

    ``tan psi / tan psi_S = (tan psi_S h - tan psi0)/(tan psi0 h - tan psi_S)``,
    ``h = tanh(alpha t cot(phi)/2)``, ``psi_S = 45 + phi/2``.  Checked by
    integrating (3.5): ``d tan psi/dt = -alpha (1 - sin phi)(tan^2 psi_S -
    tan^2 psi)/(2 sin phi)``.  Infinite where psi crosses 90 deg.
    """
    ph = _phi_rad(phi_deg)
    tS = np.tan(np.radians(45.0) + 0.5 * ph)
    t0 = np.tan(np.radians(psi0_deg))
    h = np.tanh(0.5 * alpha * np.asarray(t, dtype=float) / np.tan(ph))
    with np.errstate(divide="ignore"):
        return tS * (tS * h - t0) / (t0 * h - tS)


def simple_shear_psi_deg(t, psi0_deg, phi_deg, alpha=1.0):
    """psi(t) [deg] of (3.12) as a continuous angle, for ``-90 < psi0 < 90``.

    ``psi = atan2(tan psi_S (tan psi0 - tan psi_S h), tan psi_S - tan psi0 h)``:
    tends to ``-psi_S`` for ``psi0 < psi_S`` and to ``180 - psi_S`` (passing
    90 deg) for ``psi0 > psi_S``.
    """
    if not np.all(np.abs(np.asarray(psi0_deg, dtype=float)) < 90.0):
        raise ValueError(f"psi0_deg={psi0_deg!r} outside (-90, 90)")
    ph = _phi_rad(phi_deg)
    tS = np.tan(np.radians(45.0) + 0.5 * ph)
    t0 = np.tan(np.radians(psi0_deg))
    h = np.tanh(0.5 * alpha * np.asarray(t, dtype=float) / np.tan(ph))
    return np.degrees(np.arctan2(tS * (t0 - tS * h), tS - t0 * h))


def simple_shear_stress(psi_deg, P, phi_deg, c=0.0):
    """Shear stress ``sigma_xz`` at angle psi under ``sigma_zz = -P``, seed (3.13).

    ``sigma_xz = 2 (P sin phi + c cos phi) tan psi / ((1 - sin phi)(tan^2 psi_S + tan^2 psi))``
    (= (3.3); maximum ``P tan phi + c`` at psi_S).  Written with sin 2psi to
    stay finite at psi = 90 deg.
    """
    ph = _phi_rad(phi_deg)
    s = np.sin(ph)
    two = 2.0 * np.radians(np.asarray(psi_deg, dtype=float))
    return (P * s + c * np.cos(ph)) * np.sin(two) / (1.0 + s * np.cos(two))


# --------------------------------------------------------------------------- §4 pure shear
def pure_shear_initial_stress(X, psi_deg, phi_deg, c=0.0):
    """Stress on the yield surface with ``sigma_xx = -X`` and angle psi (§4.2)."""
    q = pure_shear_q(psi_deg, X, phi_deg, c)
    p = X + q * np.cos(2.0 * np.radians(psi_deg))
    return stress_from_invariants(p, q, psi_deg)


def pure_shear(X, psi0_deg, phi_deg, t, e=1.0, c=0.0, **kw) -> PathResult:
    """Pure shear ``u = e x, w = -e z`` (4.1) under constant ``sigma_xx = -X`` (§4)."""
    sig0 = pure_shear_initial_stress(X, psi0_deg, phi_deg, c)
    L = np.array([[e, 0.0], [0.0, -e]])
    r = integrate_path(L, sig0, t, phi_deg, c=c, hold="xx", **kw)
    return dataclasses.replace(r, psi_deg=r.psi_deg - r.psi_deg[0] + psi0_deg)


def pure_shear_steady_Z(X, phi_deg, c=0.0):
    """Steady axial pressure, seed (4.5): ``Z = (X (1 + sin phi) + 2 c cos phi)/(1 - sin phi)``."""
    ph = _phi_rad(phi_deg)
    return (X * (1.0 + np.sin(ph)) + 2.0 * c * np.cos(ph)) / (1.0 - np.sin(ph))


def pure_shear_growth_rate(e, phi_deg):
    """Growth rate ``2 e cosec(phi)`` of a perturbation of psi = 0, seed (4.6)-(4.7)."""
    return 2.0 * e / np.sin(_phi_rad(phi_deg))


def pure_shear_tan_psi(t, psi0_deg, phi_deg, e=1.0):
    """``tan psi = tan psi0 exp(2 e t cosec phi)``, seed (4.8) (integral of (4.2))."""
    ph = _phi_rad(phi_deg)
    return np.tan(np.radians(psi0_deg)) * np.exp(2.0 * e * np.asarray(t, dtype=float) / np.sin(ph))


def pure_shear_q(psi_deg, X, phi_deg, c=0.0):
    """``q = (X sin phi + c cos phi)/(1 - sin phi cos 2psi)`` under ``sigma_xx = -X``.

    ``2 q`` is what the seed prints as (4.9) (with c for c cos phi).
    """
    ph = _phi_rad(phi_deg)
    return ((X * np.sin(ph) + c * np.cos(ph))
            / (1.0 - np.sin(ph) * np.cos(2.0 * np.radians(psi_deg))))


def pure_shear_Z(psi_deg, X, phi_deg, c=0.0):
    """Axial pressure ``Z = -sigma_zz`` at angle psi under ``sigma_xx = -X``, seed (4.9) corrected.

    ``Z = X + 2 q cos 2psi
    = (X (1 + sin phi cos 2psi) + 2 c cos phi cos 2psi)/(1 - sin phi cos 2psi)``;
    maximum (4.5) at psi = 0, decreasing in |psi|.  (The printed (4.9) is 2q.)
    """
    c2 = np.cos(2.0 * np.radians(np.asarray(psi_deg, dtype=float)))
    return X + 2.0 * pure_shear_q(psi_deg, X, phi_deg, c) * c2


def pure_shear_Z_limit(X, phi_deg, c=0.0):
    """Limit of Z as psi -> +-90 deg (t -> inf), seed (4.10) corrected:
    ``(X (1 - sin phi) - 2 c cos phi)/(1 + sin phi)`` (the active state; the
    printed (4.10), ``2 (X sin phi + c)/(1 + sin phi)``, is the limit of 2q)."""
    ph = _phi_rad(phi_deg)
    return (X * (1.0 - np.sin(ph)) - 2.0 * c * np.cos(ph)) / (1.0 + np.sin(ph))


# -------------------------------------------------------------------------- §6 cylinder compression
def cylinder_compression(R, psi0_deg, phi_deg, t, k=1.0, c=0.0, **kw) -> PathResult:
    """Cylinder compression ``v_r = k r/2, v_z = -k z`` (6.1) under constant ``sigma_rr = -R``.

    Initial state: (5.6) with ``sigma_rr = -R`` and angle psi0 (the same
    algebra as :func:`pure_shear_initial_stress`).
    """
    sig0 = pure_shear_initial_stress(R, psi0_deg, phi_deg, c)
    L = np.array([[0.5 * k, 0.0], [0.0, -k]])
    r = integrate_path(L, sig0, t, phi_deg, c=c, hold="rr", geometry="axisymmetric", **kw)
    return dataclasses.replace(r, psi_deg=r.psi_deg - r.psi_deg[0] + psi0_deg)


def cylinder_steady_Z(R, phi_deg, c=0.0):
    """Steady axial pressure, seed (6.5) (same form as (4.5))."""
    return pure_shear_steady_Z(R, phi_deg, c)


def cylinder_tan_psi(t, psi0_deg, phi_deg, k=1.0):
    """``tan psi~ = tan psi~0 exp((3/2) k t cosec phi)``, seed (6.6) (cosec inside
    the exponent; printed outside), integral of (6.2)."""
    return pure_shear_tan_psi(t, psi0_deg, phi_deg, e=0.75 * k)


def cylinder_Z(psi_deg, R, phi_deg, c=0.0):
    """Axial pressure ``Z = -sigma_zz`` under ``sigma_rr = -R``, seed (6.7) corrected
    (same form as :func:`pure_shear_Z` with X -> R)."""
    return pure_shear_Z(psi_deg, R, phi_deg, c)


def cylinder_Z_limit(R, phi_deg, c=0.0):
    """Limit of (6.7) (corrected) as psi~ -> +-90 deg."""
    return pure_shear_Z_limit(R, phi_deg, c)


# --------------------------------------------------------------------------- §3.3, §4.3, §6.3 bands
def band_normal_angles(psi_deg, phi_deg):
    """Band-normal angles ``delta = psi +- (45 - phi/2)`` [deg], seed (3.29).

    ``delta`` is the angle of the band normal to the x axis (3.27); ``psi``
    the least-compressive principal direction (2.3).  Returns
    ``(delta_plus, delta_minus)``.  Simple shear at psi_S gives 90 (bands on
    the shear planes) and phi; pure shear at psi = 0 gives +-(45 - phi/2).
    Also (6.13) for the conical band with psi~.
    """
    half = 45.0 - 0.5 * np.asarray(phi_deg, dtype=float)
    _phi_rad(phi_deg)
    psi = np.asarray(psi_deg, dtype=float)
    return psi + half, psi - half


def band_line_angles(psi_deg, phi_deg):
    """Directions of the band lines to the x axis [deg, in [0, 180)]: ``delta + 90``.

    Equal to ``psi -+ (45 + phi/2)`` mod 180, i.e. the critical surfaces (2.9)
    (:func:`critical_surface_angles`); same order as :func:`band_normal_angles`.
    """
    dp, dm = band_normal_angles(psi_deg, phi_deg)
    return np.mod(dp + 90.0, 180.0), np.mod(dm + 90.0, 180.0)


def critical_surface_angles(psi_deg, phi_deg):
    """Directions [deg, in [0, 180)] of the surfaces where the critical shear
    stress is mobilized, ``psi +- (45 + phi/2)``, seed (2.9)/(5.9)."""
    half = 45.0 + 0.5 * np.asarray(phi_deg, dtype=float)
    psi = np.asarray(psi_deg, dtype=float)
    return np.mod(psi + half, 180.0), np.mod(psi - half, 180.0)


def plane_band_inclination(phi_deg):
    """Double-shearing plane band inclination to the least compressive principal
    direction: ``45 + phi/2`` [deg] (project convention; (3.29), (4.11))."""
    _phi_rad(phi_deg)
    return 45.0 + 0.5 * np.asarray(phi_deg, dtype=float)


def conical_band_normal_angles(psi_deg, phi_deg):
    """Conical band normal angles to the r axis, seed (6.13): ``psi~ +- (45 - phi/2)``."""
    return band_normal_angles(psi_deg, phi_deg)


def conical_band_semi_angle(phi_deg):
    """Vertex semi-angle of the conical band about the axis, ``45 - phi/2`` [deg],
    seed (6.14) (normal at ``delta~ = 45 - phi/2`` to r, so the wall makes
    ``delta~`` with z and ``45 + phi/2`` with the least compressive direction r)."""
    _phi_rad(phi_deg)
    return 45.0 - 0.5 * np.asarray(phi_deg, dtype=float)


def bifurcation_determinant(sigma, delta_deg, phi_deg) -> float:
    """Determinant of the band bifurcation system (3.16)-(3.18) built from the law.

    Unknowns: the tangential velocity-gradient jump ``g = gamma t`` (``g.n =
    0`` by (3.16), ``t`` the unit tangent) and the jump of pdot; equations:
    ``[sigma_dot] n = 0`` (3.17), with ``sigma_dot`` from
    :func:`jaumann_rate_plane` and :func:`material_rate`.  Computed without
    (3.29); analytically it equals ``-(q/sin phi)(sin phi - cos 2(psi - delta))**2``,
    zero exactly on (3.29) (a double root).
    """
    d = np.radians(float(delta_deg))
    n = np.array([np.cos(d), np.sin(d)])
    tv = np.array([-np.sin(d), np.cos(d)])
    s = np.asarray(sigma, dtype=float)[:3]
    L1 = np.outer(tv, n)
    cols = []
    for L, pd in ((L1, 0.0), (np.zeros((2, 2)), 1.0)):
        sd = material_rate(s, L, jaumann_rate_plane(s, L, phi_deg, pd))
        S = np.array([[sd[0], sd[2]], [sd[2], sd[1]]])
        cols.append(S @ n)
    return float(np.linalg.det(np.column_stack(cols)))
