"""Closed forms of the Hencky-cone model of a granular material with rigid particles.

Seed "The theory of finite strains of a granular material": the rheological scheme "viscous
element + rigid contact" (Fig. 3a), regularised by an elastic element (Fig. 3b); Hencky's tensor
``h = ln sqrt(l)``, ``l = F F^T``, and the Cauchy stress.  The closed-form results of its
sections 1-6 (uniform shear, Couette flow, inclined plane, plate-sheared layer), so that FE runs
can be checked against them.  numpy/scipy only.

Conventions: stress **tension positive**, ``p = -tr(sigma)/3``, ``tau = sqrt(J2)``;
``theta(h) = tr h = ln(rho0/rho)`` (1.6), ``gamma(h) = sqrt(2) |dev h|``; the cone
``K = {tau <= friction * p}``.  The seed's kappa is ``friction`` (the cone parameter,
``0 <= friction < sqrt(3)/2``) or ``stretch`` (``dx3/dxi3`` of (1.2), ``dx2/dxi2`` of (5.1));
``nu = sqrt(1/friction^2 - 4/3)``, ``nu_bar = sqrt(nu^2 + 1)``; ``stretch_star = rho0/rho_*``,
``n`` the exponent of (1.8); ``s = sigma^c / rho`` per unit mass, Hooke
``rho0 s = (k - 2 mu/3) theta(h) delta + 2 mu h``; SI units; angles in **degrees**.  Seed
formulas damaged in the OCR'd text ((2.5), (5.3)/(5.5)/(5.8), sec. 6, (3.1), (3.3), (5.4)) are
used corrected (checks in ``tests/unit/test_analytic_hencky.py``).

Derivation and design notes: docs/closed_forms.md.
"""

from __future__ import annotations

import numpy as np

__all__ = [
    # invariants, kinematics
    "pressure",
    "shear_intensity",
    "volume_strain",
    "shear_intensity_strain",
    "hencky_strain",
    "hooke_s",
    "energy_inner",
    "energy_norm",
    # sec. 1
    "nu_of_friction",
    "friction_of_nu",
    "nu_bar_of_nu",
    "friction_of_density",
    "dfriction_drho",
    "f_factor",
    "f_factor_general",
    "friction_of_stretch",
    "f_of_stretch",
    "dnu_dstretch",
    "dilatancy_shear",
    "uniform_shear_deformation_gradient",
    "uniform_shear_hencky",
    # sec. 2
    "cone_regime",
    "cone_projection",
    "two_rho0_phi",
    "corrective_pressure",
    "quasi_static_stress",
    "rigid_limit_stress_ratio",
    # sec. 3
    "uniform_shear_stresses",
    "uniform_shear_onset",
    # sec. 4
    "couette_flow",
    "couette_omega",
    "couette_shear_stress",
    "couette_inertial_pressure",
    "couette_inverse",
    # sec. 5
    "onset_slope",
    "friction_of_onset_slope",
    "inclined_plane_chi",
    "inclined_plane_deformation_gradient",
    "inclined_plane_hencky",
    "inclined_plane_dKdk",
    "inclined_plane_ratio",
    "inclined_plane_rate",
    "inclined_plane_transient",
    "inclined_plane_steady_velocity",
    # sec. 6
    "plate_layer_thickness",
    "plate_layer_thickness_weightless",
    "plate_layer_thickness_small_eta",
    "plate_shear_stress",
    "plate_onset_stresses",
    "plate_dead_zone_stresses",
    "plate_inverse",
]

FRICTION_MAX = np.sqrt(3.0) / 2.0  # nu = 0: the dilatancy curve degenerates ("jamming")
_I = np.eye(3)


# =========================================================================== invariants
def pressure(s):
    """``p = -tr(s)/3`` of a 3x3 tensor (compression positive)."""
    return -np.trace(np.asarray(s, dtype=float)) / 3.0


def _dev(a):
    a = np.asarray(a, dtype=float)
    return a - np.trace(a) / 3.0 * _I


def shear_intensity(s):
    """Seed's ``tau(s) = [sum_{i<j} (s_i - s_j)^2 / 6]^{1/2} = |dev s|/sqrt(2)``."""
    d = _dev(s)
    return np.sqrt(0.5 * np.sum(d * d))


def volume_strain(h):
    """``theta(h) = h_1 + h_2 + h_3 = tr h``; with (1.6) ``theta = ln(rho0/rho)``."""
    return float(np.trace(np.asarray(h, dtype=float)))


def shear_intensity_strain(h):
    """Seed's ``gamma(h) = [2 sum_{i<j} (h_i - h_j)^2 / 3]^{1/2} = sqrt(2) |dev h|``."""
    d = _dev(h)
    return np.sqrt(2.0 * np.sum(d * d))


def hencky_strain(F):
    """Hencky's tensor ``h = ln sqrt(l)``, ``l = F F^T`` (``F_ij = dx_i/dxi_j``).

    The seed writes ``l = (grad_xi x)^* . grad_xi x`` with
    ``(grad_xi x)_ij = dx_j/dxi_i``, i.e. ``grad_xi x = F^T``: the same ``l``.
    Computed by eigen-decomposition (numpy ``eigh``).
    """
    F = np.asarray(F, dtype=float)
    w, V = np.linalg.eigh(F @ F.T)
    return (V * (0.5 * np.log(w))) @ V.T


def hooke_s(h, k, mu, rho0):
    """Tensor ``s`` of Hooke's law ``rho0 s = (k - 2mu/3) theta(h) delta + 2 mu h`` (sec. 2).

    Then ``p(s) = -k theta(h)/rho0`` and ``tau(s) = mu gamma(h)/rho0``.
    """
    h = np.asarray(h, dtype=float)
    return ((k - 2.0 * mu / 3.0) * np.trace(h) * _I + 2.0 * mu * h) / rho0


def energy_inner(a, b, k, mu):
    """Energy scalar product ``(a, b) = p(a) p(b)/k + dev a : dev b/(2 mu)``.

    It equals the seed's ``(a, b) = a : h_b/rho0`` with ``h_b`` the strain of
    ``b`` by Hooke's law, and ``(s, s) = |s|^2 = p^2/k + tau^2/mu`` (2.3).
    """
    return pressure(a) * pressure(b) / k + np.sum(_dev(a) * _dev(b)) / (2.0 * mu)


def energy_norm(s, k, mu):
    """``|s| = sqrt(p^2(s)/k + tau^2(s)/mu)`` (2.3)."""
    return np.sqrt(energy_inner(s, s, k, mu))


# =========================================================================== sec. 1: cone, (1.8)
def nu_of_friction(friction):
    """``nu = sqrt(1/friction^2 - 4/3)`` (after (1.3)); needs ``0 < friction < sqrt(3)/2``.

    ``nu`` is the slope ``dchi/dstretch`` of the dilatancy curve at the origin;
    ``friction -> 0`` gives ``nu -> inf`` (returned as ``inf``).
    """
    x = np.asarray(friction, dtype=float)
    if np.any(x < 0) or np.any(x >= FRICTION_MAX) or np.any(~np.isfinite(x)):
        raise ValueError(f"friction={friction!r} must lie in [0, sqrt(3)/2)")
    with np.errstate(divide="ignore"):
        return np.sqrt(1.0 / x**2 - 4.0 / 3.0)


def friction_of_nu(nu):
    """Inverse of :func:`nu_of_friction`: ``friction = 1/sqrt(nu^2 + 4/3)``."""
    return 1.0 / np.sqrt(np.asarray(nu, dtype=float) ** 2 + 4.0 / 3.0)


def nu_bar_of_nu(nu):
    """``nu_bar = sqrt(nu^2 + 1) = sqrt(1/friction^2 - 1/3)`` (sec. 5, printed
    "nu = sqrt(nu^2+1)")."""
    return np.sqrt(np.asarray(nu, dtype=float) ** 2 + 1.0)


def friction_of_density(rho, friction0, rho0, rho_star, n):
    """Power law (1.8): ``friction0 ((1 - rho_*/rho)/(1 - rho_*/rho0))^n`` for
    ``rho > rho_*``, 0 at and below ``rho_*`` also for ``n = 0`` (as the FE material,
    ``HenckyCone.friction``; ``rho_* < rho0`` the critical density, kg/m^3)."""
    rho = np.asarray(rho, dtype=float)
    x = np.clip(1.0 - rho_star / rho, 0.0, None) / (1.0 - rho_star / rho0)
    # 0 below rho_* for every n (x**0 = 1 would give friction0 there for n = 0)
    return friction0 * np.where(x > 0.0, x**n, 0.0)


def dfriction_drho(rho, friction0, rho0, rho_star, n):
    """Derivative of (1.8): ``dfriction/drho = n friction rho_* / (rho (rho - rho_*))``
    for ``rho > rho_*``, 0 below.  Unbounded as ``rho -> rho_*+`` when ``n < 1``."""
    rho = np.asarray(rho, dtype=float)
    x = np.clip(1.0 - rho_star / rho, 0.0, None) / (1.0 - rho_star / rho0)
    with np.errstate(divide="ignore", invalid="ignore"):
        # d/drho of x^n = n x^(n-1) (rho_*/rho^2)/(1 - rho_*/rho0)
        d = friction0 * n * x ** (n - 1.0) * (rho_star / rho**2) / (1.0 - rho_star / rho0)
    return np.where(rho > rho_star, d, 0.0)


def f_factor_general(rho, friction, dfriction, rho0):
    """``f = 1 + (rho/friction)(dfriction/drho) ln(rho0/rho)`` (after (2.7)), any law."""
    return 1.0 + rho / friction * dfriction * np.log(rho0 / rho)


def f_factor(rho, friction0, rho0, rho_star, n):
    """``f`` for the power law (1.8): ``1 + n rho_*/(rho - rho_*) ln(rho0/rho)`` (sec. 3).

    ``f = 1`` at ``rho = rho0``; ``f > 1`` on dilation (``rho_* < rho < rho0``);
    returned as ``inf`` for ``rho <= rho_*``.  ``friction0`` is unused (kept for
    a uniform signature).  The limit state with variable friction is
    ``tau(sigma^c) = friction p(sigma^c)/f`` (2.8).
    """
    rho = np.asarray(rho, dtype=float)
    with np.errstate(divide="ignore", invalid="ignore"):
        f = 1.0 + n * rho_star / (rho - rho_star) * np.log(rho0 / rho)
    return np.where(rho > rho_star, f, np.inf)


def friction_of_stretch(stretch, friction0, stretch_star, n):
    """(1.8) at ``rho = rho0/stretch``: ``friction0 ((k* - k)/(k* - 1))^n`` (0 for ``k >= k*``).

    ``stretch_star=None`` (or ``inf``) means constant friction ``friction0``.
    """
    k = np.asarray(stretch, dtype=float)
    if stretch_star is None or not np.isfinite(stretch_star):
        return friction0 * np.ones_like(k)
    x = np.clip((stretch_star - k) / (stretch_star - 1.0), 0.0, None)
    # 0 for k >= k* for every n (x**0 = 1 would give friction0 there for n = 0)
    return friction0 * np.where(x > 0.0, x**n, 0.0)


def f_of_stretch(stretch, stretch_star, n):
    """``f`` at ``rho = rho0/stretch``: ``1 + n k ln(k)/(k* - k)`` (``inf`` for ``k >= k*``;
    1 for constant friction, ``stretch_star=None``)."""
    k = np.asarray(stretch, dtype=float)
    if stretch_star is None or not np.isfinite(stretch_star):
        return np.ones_like(k)
    with np.errstate(divide="ignore", invalid="ignore"):
        f = 1.0 + n * k * np.log(k) / (stretch_star - k)
    return np.where(k < stretch_star, f, np.inf)


def dnu_dstretch(stretch, friction0, stretch_star, n):
    """``dnu/dk = n/(friction^2 nu (k* - k))`` (printed after Fig. 6).

    The same expression with ``nu -> nu_bar`` is ``dnu_bar/dk`` (because
    ``nu_bar^2 - nu^2`` is constant).  0 for constant friction.
    """
    k = np.asarray(stretch, dtype=float)
    if stretch_star is None or not np.isfinite(stretch_star):
        return np.zeros_like(k)
    fr = friction_of_stretch(k, friction0, stretch_star, n)
    nu = nu_of_friction(fr)
    return n / (fr**2 * nu * (stretch_star - k))


# =========================================================================== sec. 1: dilatancy
def dilatancy_shear(stretch, nu):
    """Dilatancy curve (1.7) in Hencky strain: ``chi = k^(nu/2) - k^(-nu/2)``.

    For combined extension (stretch ``k`` along x3) and simple shear ``chi`` in
    the x1,x2 plane, kinematics (1.2); it is ``friction gamma(h) = theta(h)``
    solved for ``chi`` (``l_1 = k^nu``).  With friction depending on density,
    pass ``nu`` evaluated at ``rho = rho0/k``.  Small strain: ``chi ~ nu (k-1)``.
    """
    L = np.log(np.asarray(stretch, dtype=float))
    return 2.0 * np.sinh(0.5 * np.asarray(nu, dtype=float) * L)


def uniform_shear_deformation_gradient(chi, stretch):
    """``F_ij = dx_i/dxi_j`` of (1.2): ``x1 = xi1, x2 = xi2 + chi xi1, x3 = k xi3``."""
    return np.array([[1.0, 0.0, 0.0], [chi, 1.0, 0.0], [0.0, 0.0, stretch]])


def uniform_shear_hencky(stretch, nu):
    """Hencky tensor (3.1) on the dilatancy curve (1.7) (closed form).

    ``h11 = -h22 = -(nu/2) tanh(nu ln k/2) ln k``, ``h12 = nu ln k/(k^(nu/2)+k^(-nu/2))``,
    ``h33 = ln k`` (the printed (3.1) is the same with the 1/2 misplaced by OCR).
    """
    L = np.log(stretch)
    h11 = -0.5 * nu * np.tanh(0.5 * nu * L) * L
    h12 = 0.5 * nu * L / np.cosh(0.5 * nu * L)
    return np.array([[h11, h12, 0.0], [h12, -h11, 0.0], [0.0, 0.0, L]])


# ========================================================================== sec. 2: cone projection
def cone_regime(s, friction, k, mu):
    """Regime of the projection onto ``K`` in the energy norm: 'inside'
    (``tau <= friction p``), 'apex' (``mu p + friction k tau <= 0``) or 'surface'."""
    p, tau = pressure(s), shear_intensity(s)
    if tau <= friction * p:
        return "inside"
    if mu * p + friction * k * tau <= 0.0:
        return "apex"
    return "surface"


def cone_projection(s, friction, k, mu):
    """Projection ``s^pi`` of a 3x3 tensor onto the Mises-Schleicher cone
    ``K = {tau <= friction p}`` in the energy norm ``|s|^2 = p^2/k + tau^2/mu`` (sec. 2).

    * inside: ``s^pi = s`` (Kelvin-Voigt),
    * apex (``mu p(s) + friction k tau(s) <= 0``, i.e. ``h`` in ``C``): ``s^pi = 0``
      (viscous flow),
    * surface: ``p(s^pi) = (mu p + friction k tau)/(mu + friction^2 k)``,
      ``s^pi/p(s^pi) = -(1 - friction p/tau) delta + (friction/tau) s``.
    """
    s = np.asarray(s, dtype=float)
    reg = cone_regime(s, friction, k, mu)
    if reg == "inside":
        return s.copy()
    if reg == "apex":
        return np.zeros((3, 3))
    p, tau = pressure(s), shear_intensity(s)
    ppi = (mu * p + friction * k * tau) / (mu + friction**2 * k)
    return ppi * (-(1.0 - friction * p / tau) * _I + friction / tau * s)


def two_rho0_phi(h, friction, k, mu):
    """``2 rho0 Phi(h)`` of the elastic granular medium (piecewise formula after (2.4)).

    0 if ``friction gamma <= theta`` (in C); ``k theta^2 + mu gamma^2`` if
    ``mu gamma + friction k theta <= 0`` (elastic); else
    ``mu k/(mu + friction^2 k) (friction gamma - theta)^2``.  Equals
    ``rho0^2 |s^pi|^2`` with ``s`` from Hooke's law (``Phi = rho0 |s^pi|^2/2``).
    Units: stress (energy per volume x 2).
    """
    th, ga = volume_strain(h), shear_intensity_strain(h)
    if friction * ga <= th:
        return 0.0
    if mu * ga + friction * k * th <= 0.0:
        return k * th**2 + mu * ga**2
    return mu * k / (mu + friction**2 * k) * (friction * ga - th) ** 2


def corrective_pressure(h, k, mu, rho0, friction0, rho_star, n):
    """Corrective pressure ``q`` of (2.5), derived from ``sigma^c = rho dPhi/dh`` with
    friction = (1.8) at ``rho = rho0 exp(-theta(h))`` and ``drho/dh = -rho delta``:

    ``q = (rho/rho0) * mu k/(mu + friction^2 k)^2 * (mu gamma + friction k theta)_+
    * (friction gamma - theta)_+ * rho dfriction/drho``.

    (The factor ``rho/rho0`` is absent from the printed (2.5); it comes from
    ``rho * dPhi/dfriction * dfriction/dh`` with ``Phi = rho0|s^pi|^2/2``,
    ``|s^pi|^2 ~ 1/rho0^2``.)  Units: stress.  ``sigma^c = rho s^pi - q delta``.
    """
    th, ga = volume_strain(h), shear_intensity_strain(h)
    rho = rho0 * np.exp(-th)
    fr = float(friction_of_density(rho, friction0, rho0, rho_star, n))
    dfr = float(dfriction_drho(rho, friction0, rho0, rho_star, n))
    a = max(mu * ga + fr * k * th, 0.0)
    b = max(fr * ga - th, 0.0)
    if a == 0.0 or b == 0.0:
        return 0.0
    return (rho / rho0) * mu * k / (mu + fr**2 * k) ** 2 * a * b * rho * dfr


def quasi_static_stress(h, k, mu, rho0, friction0, rho_star, n):
    """``sigma^c = rho s^pi - q delta`` (2.4)-(2.5) of the elastic model, friction (1.8).

    ``s`` from Hooke's law, ``rho = rho0 exp(-theta(h))``, ``q`` from
    :func:`corrective_pressure`.  Tension positive, units of stress.
    """
    th = volume_strain(h)
    rho = rho0 * np.exp(-th)
    fr = float(friction_of_density(rho, friction0, rho0, rho_star, n))
    spi = cone_projection(hooke_s(h, k, mu, rho0), fr, k, mu)
    return rho * spi - corrective_pressure(h, k, mu, rho0, friction0, rho_star, n) * _I


def rigid_limit_stress_ratio(h, friction, f):
    """``sigma^c/p(sigma^c)`` of the rigid medium in the limit state (2.2) with ``q_inf``:

    ``-(1 + 2 friction^2/(3f)) delta + (2 friction/(f gamma(h))) h``; deviator
    proportional to ``dev h``, ``tau = friction p/f`` (2.8).  Valid on the
    dilatancy surface ``friction gamma(h) = theta(h)``, ``h != 0``.
    """
    ga = shear_intensity_strain(h)
    return (-(1.0 + 2.0 * friction**2 / (3.0 * f)) * _I
            + 2.0 * friction / (f * ga) * np.asarray(h, float))


# =========================================================================== sec. 3: uniform shear
def uniform_shear_stresses(stretch, p0, friction0, stretch_star=None, n=0.5, sigma33_v=0.0):
    """Quasi-static stresses (3.3) of uniform shear (1.2) on the dilatancy curve (1.7)
    after axial compression ``p0`` [Pa]; x3 is the axial direction (stretch
    ``k = dx3/dxi3``, total ``sigma33 = -p0``), x1,x2 the shear plane.

    friction and ``f`` at ``rho = rho0/k`` by (1.8) (``stretch_star=None``:
    constant friction, ``f = 1``).  ``sigma33_v = (m + 4 eta/3) kdot/k`` the
    axial viscous stress (3.2), 0 for quasi-static.  Returns a dict of arrays
    ``s11, s22, s33, s12, p`` (``sigma^c`` components, tension positive, and
    ``p = p(sigma^c) = (p0 + sigma33_v)/(1 - 4 friction^2/(3f))``):

    ``sigma_kk/p = ((-1)^k nu tanh(nu ln k/2) - 2/3) friction^2/f - 1`` (k = 1, 2),
    ``sigma_12/p = nu friction^2/(f cosh(nu ln k/2))``, ``sigma_33^c = -p0 - sigma33_v``.
    As ``k -> 1`` these tend to (3.4), :func:`uniform_shear_onset`.
    """
    k = np.asarray(stretch, dtype=float)
    fr = friction_of_stretch(k, friction0, stretch_star, n)
    f = f_of_stretch(k, stretch_star, n)
    nu = nu_of_friction(fr)  # inf where the friction vanishes (k >= k*)
    L = np.log(k)
    live = fr > 0
    with np.errstate(all="ignore"):
        x = 0.5 * nu * L
        nuT = np.where(live, nu * np.tanh(x), 0.0)         # nu tanh(nu ln k/2)
        nusech = np.where(live, nu / np.cosh(x), 0.0)      # 2 nu/(k^(nu/2) + k^(-nu/2))
        c2 = np.where(live, fr**2 / f, 0.0)                # friction^2/f
    p = (p0 + sigma33_v) / (1.0 - 4.0 * c2 / 3.0)
    s11 = p * ((-nuT - 2.0 / 3.0) * c2 - 1.0)
    s22 = p * ((nuT - 2.0 / 3.0) * c2 - 1.0)
    s33 = p * (4.0 * c2 / 3.0 - 1.0)
    return {"s11": s11, "s22": s22, "s33": s33, "s12": p * nusech * c2, "p": p}


def uniform_shear_onset(p0, friction0):
    """Onset limit state (3.4)/(6.1): ``sigma11 = sigma22 = -p0(1 + 2/nu0^2)``,
    ``sigma12 = p0/nu0``, ``sigma33 = -p0`` (x3 axial).  Returns ``(s11, s22, s33, s12)``."""
    nu0 = nu_of_friction(friction0)
    s = -p0 * (1.0 + 2.0 / nu0**2)
    return s, s, -p0 + 0.0 * s, p0 / nu0


# =========================================================================== sec. 4: Couette flow
def couette_flow(r0, omega0, eta, p0, friction0):
    """Steady Couette flow (sec. 4), inner cylinder radius ``r0`` [m] at angular velocity
    ``omega0`` [1/s], outer cylinder at infinity, axial pressure ``p0`` [Pa],
    viscosity ``eta`` [Pa s].  Returns a dict:

    ``r1 = r0 sqrt(1 + 2 eta omega0 nu0/p0)`` (flow-zone radius),
    ``p1 = p0 (1 + 2/nu0^2)`` (pressure in the flow zone, ``sigma_r = sigma_phi =
    sigma_z = -p1``), ``A = omega0 r0^2/(r1^2 - r0^2)``,
    ``M0 = -2 pi r0^2 sigma_rphi(r0) = 4 pi eta A r1^2`` [N] (torque per unit length),
    ``M0_star = 2 pi r0^2 p0/nu0`` (threshold of flow), ``nu0``.
    """
    nu0 = float(nu_of_friction(friction0))
    r1 = r0 * np.sqrt(1.0 + 2.0 * eta * omega0 * nu0 / p0)
    A = omega0 * r0**2 / (r1**2 - r0**2)
    M0 = -2.0 * np.pi * r0**2 * couette_shear_stress(r0, r0, r1, omega0, eta)
    return {"r1": r1, "p1": p0 * (1.0 + 2.0 / nu0**2), "A": A, "M0": M0,
            "M0_star": 2.0 * np.pi * r0**2 * p0 / nu0, "nu0": nu0}


def couette_omega(r, r0, r1, omega0):
    """(4.3): ``omega = A (r1^2/r^2 - 1)`` in ``r0 <= r <= r1``, 0 beyond."""
    r = np.asarray(r, dtype=float)
    A = omega0 * r0**2 / (r1**2 - r0**2)
    return np.where(r <= r1, A * (r1**2 / r**2 - 1.0), 0.0)


def couette_shear_stress(r, r0, r1, omega0, eta):
    """(4.3): ``sigma_rphi = -2 eta A r1^2/r^2`` (flow zone and, statically, the dead zone)."""
    r = np.asarray(r, dtype=float)
    A = omega0 * r0**2 / (r1**2 - r0**2)
    return -2.0 * eta * A * r1**2 / r**2


def couette_inertial_pressure(r, r1, A, p1, rho_star):
    """(4.5) with rotational inertia: ``p = p1 - rho_* A^2/2 (r1^4/r^2 + 4 r1^2 ln(r/r1) - r^2)``
    ``= p1 + rho_* int_{r1}^r omega^2 r dr``."""
    r = np.asarray(r, dtype=float)
    return p1 - 0.5 * rho_star * A**2 * (r1**4 / r**2 + 4.0 * r1**2 * np.log(r / r1) - r**2)


def couette_inverse(M0, r0, r1, omega0, p0):
    """Inverse relations (4.4): ``1/nu0 = M0/(2 pi r1^2 p0)``,
    ``eta = M0/(4 pi omega0) (1/r0^2 - 1/r1^2)``.  Returns ``(nu0, eta)``."""
    nu0 = 2.0 * np.pi * r1**2 * p0 / M0
    eta = M0 / (4.0 * np.pi * omega0) * (1.0 / r0**2 - 1.0 / r1**2)
    return nu0, eta


# =========================================================================== sec. 5: inclined plane
def onset_slope(friction0):
    """Slope ``alpha0`` [deg] of limit equilibrium: ``cot(alpha0) = nu0`` (sec. 5)."""
    return np.degrees(np.arctan(1.0 / nu_of_friction(friction0)))


def friction_of_onset_slope(alpha0_deg):
    """``friction0 = sqrt(3) sin(alpha0)/sqrt(3 + sin^2(alpha0))`` (sec. 5), inverse of
    :func:`onset_slope` (Mises-Schleicher cone inscribed in the Coulomb-Mohr cone)."""
    s = np.sin(np.radians(alpha0_deg))
    return np.sqrt(3.0) * s / np.sqrt(3.0 + s**2)


def inclined_plane_chi(stretch, nu_bar):
    """(5.2): ``chi = sqrt((k^(nu_bar-1) - 1)(1 - k^(-nu_bar-1)))`` -- the dilatancy
    condition ``l_1 = k^(1+nu_bar)`` for the kinematics (5.1) (exponent signs as printed,
    rederived: ``k^2 chi^2 = l1 + l2 - 1 - k^2 = (k^nu_bar - k)(k - k^-nu_bar)``)."""
    L = np.log(np.asarray(stretch, dtype=float))
    nb = np.asarray(nu_bar, dtype=float)
    return np.sqrt(np.expm1((nb - 1.0) * L) * (-np.expm1(-(nb + 1.0) * L)))


def inclined_plane_deformation_gradient(chi, stretch):
    """``F_ij = dx_i/dxi_j`` of (5.1): ``dx1 = dxi1 + k chi dxi2``, ``dx2 = k dxi2``,
    ``dx3 = dxi3``."""
    return np.array([[1.0, stretch * chi, 0.0], [0.0, stretch, 0.0], [0.0, 0.0, 1.0]])


def inclined_plane_hencky(stretch, nu_bar):
    """Hencky tensor on the dilatancy curve (5.2) (closed forms after (5.2)):

    ``h11 = ((1+nb)/2 - nb (k - k^-nb)/(k^nb - k^-nb)) ln k``,
    ``h22 = ((1+nb)/2 - nb (k^nb - k)/(k^nb - k^-nb)) ln k``,
    ``h12 = nb ln k sqrt((k^nb - k)(k - k^-nb))/(k^nb - k^-nb)``, ``h33 = 0``.
    """
    k = float(stretch)
    nb = float(nu_bar)
    L = np.log(k)
    D = k**nb - k**-nb
    h11 = ((1 + nb) / 2 - nb * (k - k**-nb) / D) * L
    h22 = ((1 + nb) / 2 - nb * (k**nb - k) / D) * L
    h12 = nb * L * np.sqrt((k**nb - k) * (k - k**-nb)) / D
    return np.array([[h11, h12, 0.0], [h12, h22, 0.0], [0.0, 0.0, 0.0]])


def _inclined_terms(stretch, friction0, stretch_star, n):
    """Overflow-safe pieces of (5.5) at one stretch ``k`` (1 <= k < k*).

    Returns ``(ratio, G_scaled, E)`` with ``ratio`` = RHS of (5.5)
    (= sigma12^c/sigma22^c), ``E = k^(-nb/2)`` and ``G_scaled = E d(k chi)/dk``.
    """
    k = float(stretch)
    fr = float(friction_of_stretch(k, friction0, stretch_star, n))
    f = float(f_of_stretch(k, stretch_star, n))
    nu = float(nu_of_friction(fr))
    nb = np.sqrt(nu**2 + 1.0)
    L = np.log(k)
    if L <= 1e-150:  # k = 1: limits, ratio -> nu/(4/3 - f/friction^2), (k chi)' -> nu
        return nu / (4.0 / 3.0 - f / fr**2), nu, 1.0
    dnb = float(dnu_dstretch(k, friction0, stretch_star, n)) * nu / nb  # d nu_bar/dk
    E = np.exp(-0.5 * nb * L)
    a = -np.expm1(-(nb - 1.0) * L)        # (k^nb - k) = k^nb a
    b = -k * np.expm1(-(nb + 1.0) * L)    # (k - k^-nb) = b
    d = -np.expm1(-2.0 * nb * L)          # (k^nb - k^-nb) = k^nb d
    rab = np.sqrt(a * b)                  # k chi = k^(nb/2) rab
    c = (1.0 + 3.0 * nb) / 6.0 - f / (2.0 * fr**2)
    ratio = nb * rab * E / (c * d - nb * a)
    G_scaled = ((nb + 1.0) * a + (nb - 1.0) * b * E * E + dnb * d * k * L) / (2.0 * rab)
    return ratio, G_scaled, E


def inclined_plane_dKdk(stretch, friction0, stretch_star, n):
    """``d(k chi)/dk`` along (5.2) with nu_bar = nu_bar(friction(rho0/k)) (printed formula,
    confirmed): ``[(nb+1)(k^nb - k) + (nb-1)(k - k^-nb) + nb' (k^nb - k^-nb) k ln k] /
    (2 sqrt((k^nb - k)(k - k^-nb)))``, so ``(k chi)^. = d(k chi)/dk * kdot``.  ``nu0`` at k = 1."""
    _, G, E = _inclined_terms(stretch, friction0, stretch_star, n)
    return G / E


def inclined_plane_ratio(stretch, friction0, stretch_star, n):
    """RHS of (5.5): ``sigma12^c/sigma22^c = nb sqrt((k^nb-k)(k-k^-nb)) /
    (((1+3nb)/6 - f/(2 friction^2))(k^nb - k^-nb) - nb (k^nb - k))`` (negative).
    Tends to ``nu/(4/3 - f/friction^2)`` (5.8) as k -> 1."""
    return _inclined_terms(stretch, friction0, stretch_star, n)[0]


def inclined_plane_rate(stretch, depth_load, alpha_deg, m_over_eta, friction0, stretch_star, n,
                        normal_viscosity=4.0 / 3.0):
    """``dk/ds`` of the transient (5.5) solved for ``kdot``:

    ``eta kdot [(k chi)' - r (m/eta + c_v)] = k S (sin a + r cos a)``,
    ``r`` = :func:`inclined_plane_ratio`, ``S = rho0 g (a0 - xi2)``, ``c_v = 4/3``
    (Stokes; the seed prints 1/3).  In units where ``depth_load = S/eta`` [1/s]
    this returns ``kdot`` [1/s]; with ``depth_load = R (1 - xi2/a0)`` it returns
    ``dk/dt_nondim``, ``t_nondim = t v0/a0``.  0 for ``k >= k*``.
    """
    k = float(stretch)
    if stretch_star is not None and k >= stretch_star:
        return 0.0
    sa, ca = np.sin(np.radians(alpha_deg)), np.cos(np.radians(alpha_deg))
    r, G, E = _inclined_terms(max(k, 1.0), friction0, stretch_star, n)
    return k * depth_load * (sa + r * ca) * E / (G - r * E * (m_over_eta + normal_viscosity))


def inclined_plane_transient(xi2_over_a0, t_nondim, alpha_deg, R, m_over_eta, friction0,
                             stretch_star, n, normal_viscosity=4.0 / 3.0, rtol=1e-10):
    """Slow transient dilatant flow of a layer on an inclined plane (sec. 5, eq. (5.5)).

    ``xi2_over_a0``: material (Lagrangian) heights ``xi2/a0`` in [0, 1] above the
    rough plane (``a0`` initial thickness); ``t_nondim = t v0/a0``;
    ``R = rho0 g a0^2/(eta v0)``; ``m_over_eta`` the ratio of the bulk and shear
    viscosities; ``friction0, stretch_star, n`` the law (1.8).  Returns
    ``kappa[i_t, i_xi]`` (the stretch ``dx2/dxi2``), starting from ``kappa = 1``.

    Because ``S/eta`` enters (5.5) only as a time-scale factor, ``kappa(t, xi2) =
    K(R (1 - xi2/a0) t)`` with one universal curve ``K(s)`` solved once by
    ``solve_ivp`` (DOP853, dense output).  For ``alpha <= alpha0``
    (:func:`onset_slope`) no dilatant motion exists and ``kappa = 1`` is returned.
    """
    xi = np.atleast_1d(np.asarray(xi2_over_a0, dtype=float))
    t = np.atleast_1d(np.asarray(t_nondim, dtype=float))
    if np.any(xi < 0) or np.any(xi > 1) or np.any(t < 0):
        raise ValueError("need 0 <= xi2/a0 <= 1 and t_nondim >= 0")
    s = R * np.outer(t, 1.0 - xi)
    if alpha_deg <= onset_slope(friction0):
        return np.ones_like(s)
    smax = float(s.max())
    if smax == 0.0:
        return np.ones_like(s)
    from scipy.integrate import solve_ivp

    def rhs(_s, y):
        return [inclined_plane_rate(y[0], 1.0, alpha_deg, m_over_eta, friction0, stretch_star, n,
                                    normal_viscosity)]

    sol = solve_ivp(rhs, (0.0, smax), [1.0], method="DOP853", dense_output=True,
                    rtol=rtol, atol=1e-13)
    if not sol.success:  # pragma: no cover
        raise RuntimeError(sol.message)
    return sol.sol(s.ravel())[0].reshape(s.shape)


def inclined_plane_steady_velocity(x2, alpha_deg, rho_star, g, a_star, eta):
    """Steady profile (5.9): ``v1 = rho_* g (2 a_* x2 - x2^2) sin(alpha)/(2 eta)`` [m/s],
    ``x2`` the Euler height above the plane, ``a_* = a0 k*`` the dilated thickness,
    ``rho_* = rho0/k*`` (friction 0, ``sigma^c`` spherical, ``eta dv1/dx2 = sigma12``)."""
    x2 = np.asarray(x2, dtype=float)
    return rho_star * g * (2.0 * a_star * x2 - x2**2) * np.sin(np.radians(alpha_deg)) / (2.0 * eta)


# =========================================================================== sec. 6: moving plate
def plate_layer_thickness(p0, eta, rho_star, g, nu0, v0):
    """(6.2): ``a = (sqrt(p0^2 + 4 eta rho_* g nu0 v0) - p0)/(2 rho_* g)`` [m], the positive
    root of ``p0 a + rho_* g a^2 = eta nu0 v0`` (plate pressure ``p0``, speed ``v0``)."""
    if rho_star * g == 0.0:
        return plate_layer_thickness_small_eta(p0, eta, nu0, v0)
    return (np.sqrt(p0**2 + 4.0 * eta * rho_star * g * nu0 * v0) - p0) / (2.0 * rho_star * g)


def plate_layer_thickness_weightless(eta, rho_star, g, nu0, v0):
    """``p0 -> 0``: ``a = sqrt(eta nu0 v0/(rho_* g))``."""
    return np.sqrt(eta * nu0 * v0 / (rho_star * g))


def plate_layer_thickness_small_eta(p0, eta, nu0, v0):
    """Small viscosity: ``a ~ eta nu0 v0/p0``."""
    return eta * nu0 * v0 / p0


def plate_shear_stress(eta, v0, a):
    """Shear stress on the plate ``q0 = eta v0/a`` (linear profile ``v_x = q0 (y+a)/eta``)."""
    return eta * v0 / a


def plate_onset_stresses(p0, friction0):
    """(6.1): ``sigma_x = sigma_z = -p0(1 + 2/nu0^2)``, ``sigma_y = -p0``, ``sigma_xy = p0/nu0``;
    returns ``(sx, sy, sz, sxy)``.  Flow needs ``q0 > q0* = p0/nu0``."""
    s11, _, s33, s12 = uniform_shear_onset(p0, friction0)
    return s11, s33, s11, s12


def plate_dead_zone_stresses(y, p0, a, rho0, rho_star, g, friction0):
    """Dead-zone stresses (after (6.2)) at depth ``y <= -a``:
    ``sigma_x = sigma_z = -p2(1 + 2/nu0^2) + sqrt(3(p2^2 - p1^2))/(friction0 nu0^2)``,
    ``sigma_y = -p2``, ``sigma_xy = p1/nu0``, ``p1 = p0 + rho_* g a``,
    ``p2 = p1 - rho0 g (y + a)``.  Returns ``(sx, sy, sz, sxy)`` (on the cone K)."""
    nu0 = nu_of_friction(friction0)
    p1 = p0 + rho_star * g * a
    p2 = p1 - rho0 * g * (np.asarray(y, dtype=float) + a)
    sx = -p2 * (1.0 + 2.0 / nu0**2) + np.sqrt(3.0 * (p2**2 - p1**2)) / (friction0 * nu0**2)
    return sx, -p2, sx, p1 / nu0 + 0.0 * p2


def plate_inverse(q0, a, p0, rho_star, g, v0):
    """Equivalent form of the solution: ``1/nu0 = q0/(p0 + rho_* g a)``,
    ``eta = q0 a/v0`` (printed "q0 a/nu0" is an OCR slip).  Returns ``(nu0, eta)``."""
    return (p0 + rho_star * g * a) / q0, q0 * a / v0
