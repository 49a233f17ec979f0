"""Grain-scale calibration: a random packing of frictional Hertz–Mindlin spheres.

Seed: "A simplified model for inelastic behavior of an idealized granular material" (after
Jenkins & Strack 1993): identical elastic spheres (shear modulus G, Poisson ratio ν, friction
μ), isotropic contact distribution, particles moving with the average strain, Hertz normal force
(4), Mindlin tangential force elastic up to T = μP (5); triaxial compression and extension at
fixed pressure.  numpy/scipy only.

Conventions of the seed (compression positive, **not** the code's): Δ = −(E33 + 2E11) volume
strain, decrease positive; γ = −(E33 − E11)/2, γ > 0 triaxial compression (axis 3);
p = −tr t / 3 and **q = −(t33 − t11)/2 = half the deviator stress**; Δ0 the volume strain of
the isotropic compression at the confining pressure (6).  The closed forms (μ̂ (5), γ*, Δ*
(13)–(16), q* (22), (23), ξ (28), h (24), (25), App. B, β (32)) are in strains over Δ0 and
stresses over p and depend on μ and ν only; the printed (15), (10), (12), (23), (6), 𝓡, 𝓙,
(16) and (32) are used corrected.

Calibration of the Nikolaevskii model: :func:`calibrate_nikolaevskii`, whose ``mapping`` text
says which mapping each parameter comes from.

Derivation and design notes: docs/closed_forms.md.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field
from functools import cached_property

import numpy as np
import scipy.optimize

from fenicsgran.materials.nikolaevskii import dilatancy_rate

__all__ = [
    "effective_friction", "tangential_normal_ratio", "slip_ratios",
    "pressure_integral", "normal_shear_ratio", "tangential_shear_ratio",
    "volume_strain_at_constant_pressure", "plastic_volume_strain", "fit_dilatancy_beta",
    "FrictionalSpheres", "isotropic_volume_strain", "aggregate_elastic_moduli",
    "drucker_prager_friction_from_yield_ratio", "calibrate_nikolaevskii", "format_calibration",
    "BETA_SMALL_STRAIN",
]

BETA_SMALL_STRAIN = -0.8
"""β of (32) as the exact small-strain limit of (27): Δ^p/Δ0 → −(4/5)(γ^p/Δ0)²."""

SQRT3 = math.sqrt(3.0)


# --------------------------------------------------------------------------- contact level
def effective_friction(mu, nu):
    """μ̂ = μ(2 − ν)/(3 − 3ν): s^el = μ̂ δ at the onset of sliding, seed (5)."""
    return mu * (2.0 - nu) / (3.0 - 3.0 * nu)


def tangential_normal_ratio(nu):
    """κ = 3(1 − ν)/(2 − ν) = μ/μ̂: elastic q^T/q^N, the ratio of (11) to (9).

    Mindlin stiffness over Hertz secant: T/P = κ s/δ while no contact slides.
    """
    return 3.0 * (1.0 - nu) / (2.0 - nu)


def slip_ratios(mu, nu, exact_slip_angle=False):
    """(ρ, ρ̃): b = ρc at first slip in compression, b = −ρ̃c in extension (§2.2.3).

    The slip condition s = μ̂δ at angle θ reads c(sin 2θ ∓ μ̂ cos 2θ) = μ̂(2b ± |c|)
    (compression/extension).  The seed takes the first slipping contact at
    θ = 45° (its "≃" after cot 2θ* = ∓μ̂): ρ = (1 − μ̂)/(2μ̂), ρ̃ = (1 + μ̂)/(2μ̂);
    this reproduces the printed numbers.  ``exact_slip_angle=True`` uses the
    maximizing angle, √(1 + μ̂²) in place of 1: ρ = (√(1+μ̂²) − μ̂)/(2μ̂),
    ρ̃ = (√(1+μ̂²) + μ̂)/(2μ̂).
    """
    mh = effective_friction(mu, nu)
    if not 0.0 < mh < 1.0:
        raise ValueError(f"μ̂ = μ(2−ν)/(3−3ν) = {mh:.4g} must lie in (0, 1) (b > 0 at first slip)")
    one = math.sqrt(1.0 + mh * mh) if exact_slip_angle else 1.0
    return (one - mh) / (2.0 * mh), (one + mh) / (2.0 * mh)


# --------------------------------------------------------------------------- orientation averages
def pressure_integral(b, c):
    """8∫₀¹ (b + c x²)^{3/2} dx, the right side of (7) (c ≥ 0) and (8) (c ≤ 0).

    At fixed pressure it equals 8Δ0^{3/2}.  Needs b > 0 and b + c ≥ 0 (no
    contact opens).  (7)'s log[(√c + √(b+c))/√b] is written asinh√(c/b).
    """
    b = float(b)
    c = float(c)
    if b <= 0.0 or b + c < 0.0:
        raise ValueError(f"b = {b!r}, c = {c!r}: need b > 0 and b + c ≥ 0 (all contacts closed)")
    if c == 0.0:
        return 8.0 * b**1.5
    head = (5.0 * b + 2.0 * c) * math.sqrt(b + c)
    if c > 0.0:
        return head + 3.0 * b * b / math.sqrt(c) * math.asinh(math.sqrt(c / b))
    return head + 3.0 * b * b / math.sqrt(-c) * math.asin(math.sqrt(-c / b))


def normal_shear_ratio(b, c, delta0=1.0):
    """q^N/p of the normal (Hertz) forces, seed (9) (c ≥ 0) and (10) (c ≤ 0, sign corrected).

    q^N/p = (3/(4Δ0^{3/2})) ∫₀¹ (b + cx²)^{3/2}(3x² − 1) dx at the pressure of
    Δ0 (6).  For |c| < 10⁻³ b the closed forms cancel badly and the
    equivalent series (9/4)c√b[2/15 + e/35 − e²/252]/Δ0^{3/2}, e = c/b, is used.
    """
    b, c = float(b), float(c)
    if b <= 0.0 or b + c < 0.0:
        raise ValueError(f"b = {b!r}, c = {c!r}: need b > 0 and b + c ≥ 0 (all contacts closed)")
    scale = 3.0 / (64.0 * delta0**1.5)
    e = c / b
    if abs(e) < 1e-3:
        return 2.25 * c * math.sqrt(b) * (2.0 / 15.0 + e / 35.0 - e * e / 252.0) / delta0**1.5
    head = math.sqrt(b + c) / c * (3 * b * b + 4 * b * c + 4 * c * c)
    if c > 0.0:
        tail = -3 * b * b * (b + 2 * c) / c**1.5 * math.asinh(math.sqrt(c / b))
    else:  # (10) with the sign of the arcsin term corrected (see docs/closed_forms.md)
        tail = +3 * b * b * math.sqrt(-c) * (b + 2 * c) / c**2 * math.asin(math.sqrt(-c / b))
    return scale * (head + tail)


def tangential_shear_ratio(b, c, nu, delta0=1.0):
    """q^T/p of the elastic (not yet sliding) tangential forces, (11)/(12) = κ·(9)/(10)."""
    return tangential_normal_ratio(nu) * normal_shear_ratio(b, c, delta0)


def volume_strain_at_constant_pressure(gamma):
    """Δ/Δ0 at shear strain γ/Δ0 on the constant-pressure path, (7)/(8) solved for Δ.

    b = Δ − 2γ, c = 6γ (strains in units of Δ0).  Valid while every contact
    stays closed (b > 0, b + c > 0) at the pressure: −0.237 < γ/Δ0 < 0.420.
    """
    g = float(gamma)
    if g == 0.0:
        return 1.0
    lo = max(2.0 * g, -4.0 * g) * (1.0 + 1e-14) + 1e-300

    def resid(D):
        return pressure_integral(D - 2.0 * g, 6.0 * g) - 8.0

    if resid(lo) > 0.0:
        raise ValueError(f"γ/Δ0 = {g!r}: contacts open before the pressure is reached "
                         f"(outside the range of (7)/(8))")
    hi = 1.0 + 4.0 * abs(g) + 1.0
    return scipy.optimize.brentq(resid, lo, hi, xtol=1e-15, rtol=1e-15)


def plastic_volume_strain(gamma_p):
    """Δ^p/Δ0 locked in after elastic unloading from plastic shear γ^p/Δ0, seed (27).

    (27) is (7) at γ = γ^p with b̂ = Δ^p + Δ0 − 2γ^p, ĉ = 6γ^p:
    Δ^p/Δ0 = Δ(γ^p)/Δ0 − 1.  Negative: dilation.  Independent of μ, ν.
    """
    return volume_strain_at_constant_pressure(gamma_p) - 1.0


def fit_dilatancy_beta(gamma_p_max=0.2, n=40):
    """Least-squares β of Δ^p/Δ0 = β(γ^p/Δ0)² (32) over n points in (0, γ^p_max].

    The seed reads β = −0.8 off its Fig. 6; the fit gives −0.793 … −0.813 for
    γ^p_max from 0.1 to 0.3, and −4/5 in the limit γ^p_max → 0.
    """
    g = np.linspace(0.0, gamma_p_max, n + 1)[1:]
    d = np.array([plastic_volume_strain(x) for x in g])
    return float(np.sum(d * g**2) / np.sum(g**4))


# --------------------------------------------------------------------------- closed forms
def _log_term(r):
    return math.log((1.0 + math.sqrt(r + 1.0)) / math.sqrt(r))


def _asin_term(rt):
    return math.asin(math.sqrt(1.0 / rt))


@dataclass(frozen=True)
class FrictionalSpheres:
    """Closed forms of the seed for grains of friction μ and Poisson ratio ν.

    Strains are in units of Δ0, stresses in units of p; signs as in the seed
    (γ_ext < 0, q_ext < 0).  ``exact_slip_angle``: see :func:`slip_ratios`.
    """

    mu: float
    nu: float
    exact_slip_angle: bool = False
    beta: float = field(default=BETA_SMALL_STRAIN)
    """Dilatancy coefficient of (32) (default −4/5, the small-strain limit of (27))."""

    # --- §2.2.3 onset of sliding -------------------------------------------
    @cached_property
    def mu_hat(self):
        """Effective friction μ̂ = μ(2 − ν)/(3 − 3ν) (5)."""
        return effective_friction(self.mu, self.nu)

    @cached_property
    def kappa(self):
        """q^T/q^N in the elastic range, 3(1 − ν)/(2 − ν)."""
        return tangential_normal_ratio(self.nu)

    @cached_property
    def rho(self):
        """ρ of the first slip in compression (§2.2.3)."""
        return slip_ratios(self.mu, self.nu, self.exact_slip_angle)[0]

    @cached_property
    def rho_tilde(self):
        """ρ̃ of the first slip in extension (§2.2.3)."""
        return slip_ratios(self.mu, self.nu, self.exact_slip_angle)[1]

    @cached_property
    def _F_com(self):
        r = self.rho
        return (5 * r + 2) * math.sqrt(r + 1) + 3 * r * r * _log_term(r)

    @cached_property
    def _F_ext(self):
        r = self.rho_tilde
        return (5 * r - 2) * math.sqrt(r - 1) + 3 * r * r * _asin_term(r)

    @cached_property
    def _G_com(self):
        r = self.rho
        return math.sqrt(1 + r) * (3 * r * r + 4 * r + 4) - 3 * r * r * (r + 2) * _log_term(r)

    @cached_property
    def _G_ext(self):
        r = self.rho_tilde
        return -math.sqrt(r - 1) * (3 * r * r - 4 * r + 4) + 3 * r * r * (r - 2) * _asin_term(r)

    @cached_property
    def gamma_com(self):
        """γ*_com/Δ0 = (2/3)[(5ρ+2)√(ρ+1) + 3ρ² log((1+√(ρ+1))/√ρ)]^{−2/3}   (13)."""
        return (2.0 / 3.0) * self._F_com ** (-2.0 / 3.0)

    @cached_property
    def delta_com(self):
        """Δ*_com/Δ0 = 2(1 + 3ρ) γ*_com/Δ0   (14)."""
        return 2.0 * (1.0 + 3.0 * self.rho) * self.gamma_com

    @cached_property
    def gamma_ext(self):
        """γ*_ext/Δ0 = −(2/3)[(5ρ̃−2)√(ρ̃−1) + 3ρ̃² asin(1/√ρ̃)]^{−2/3}   (15), corrected."""
        return -(2.0 / 3.0) * self._F_ext ** (-2.0 / 3.0)

    @cached_property
    def delta_ext(self):
        """Δ*_ext/Δ0 = (−γ*_ext/Δ0)(6ρ̃ − 2)   (16)."""
        return -self.gamma_ext * (6.0 * self.rho_tilde - 2.0)

    # --- §2.2.5 yield stresses ------------------------------------------------
    @cached_property
    def qN_com(self):
        """q*N_com/p = (9√6/32)[√(1+ρ)(3ρ²+4ρ+4) − 3ρ²(ρ+2) log(…)](γ*_com/Δ0)^{3/2}   (22)."""
        return 9 * math.sqrt(6) / 32 * self._G_com * self.gamma_com**1.5

    @cached_property
    def qT_com(self):
        """q*T_com/p = κ q*N_com/p   ((23); 3√6/8 = κ·9√6/32 at ν = 0.2)."""
        return self.kappa * self.qN_com

    @cached_property
    def qN_ext(self):
        """q*N_ext/p = (9√6/32)[−√(ρ̃−1)(3ρ̃²−4ρ̃+4) + 3ρ̃²(ρ̃−2) asin(1/√ρ̃)](−γ*_ext/Δ0)^{3/2}."""
        return 9 * math.sqrt(6) / 32 * self._G_ext * (-self.gamma_ext) ** 1.5

    @cached_property
    def qT_ext(self):
        """q*T_ext/p = κ q*N_ext/p (the extension line of (23), corrected)."""
        return self.kappa * self.qN_ext

    @cached_property
    def xi(self):
        """Yield ratio ξ = q*/p = q*N_com/p + q*T_com/p at first slip in compression   (28)."""
        return self.qN_com + self.qT_com

    @cached_property
    def xi_ext(self):
        """|q*_ext|/p at first slip in extension (not named in the seed)."""
        return -(self.qN_ext + self.qT_ext)

    # --- App. B hardening ------------------------------------------------------
    @cached_property
    def R(self):
        """𝓡 = (9/32)[…](8/[(5ρ+2)√(ρ+1) + 3ρ² log(…)])^{1/3} = (q*N_com/p)/(γ*_com/Δ0) (App. B)."""
        return 9.0 / 32.0 * self._G_com * (8.0 / self._F_com) ** (1.0 / 3.0)

    @cached_property
    def J(self):
        """𝓙 of App. B in the seed's sign convention, = (q*N_ext/p)/(γ*_ext/Δ0) > 0.

        (The seed writes the bracket −√(ρ̃−1)(…) + 3ρ̃²(ρ̃−2) asin(…), which is
        negative; q^N_ext/p = 𝓙 γ/Δ0 < 0 for γ < 0 needs 𝓙 > 0, so the magnitude
        is returned.)
        """
        return -9.0 / 32.0 * self._G_ext * (8.0 / self._F_ext) ** (1.0 / 3.0)

    @cached_property
    def h_com(self):
        """h_com = 5𝓡/3: q/p = ξ + h_com γ^p/Δ0 beyond first slip   (App. B, (24), (29))."""
        return 5.0 * self.R / 3.0

    @cached_property
    def h_ext(self):
        """h_ext = 5𝓙/3 (App. B)."""
        return 5.0 * self.J / 3.0

    def normal_shear_ratio_at(self, gamma):
        """q^N/p on the constant-pressure path at γ/Δ0, (7)/(8) with (9)/(10)."""
        D = volume_strain_at_constant_pressure(gamma)
        return normal_shear_ratio(D - 2.0 * gamma, 6.0 * gamma)

    def plastic_shear(self, gamma):
        """γ^p/Δ0 = (3/5)(γ − γ*)/Δ0 beyond first slip, (19) (γ > γ*_com), (20) (γ < γ*_ext)."""
        if gamma >= self.gamma_com:
            return 0.6 * (gamma - self.gamma_com)
        if gamma <= self.gamma_ext:
            return 0.6 * (gamma - self.gamma_ext)
        return 0.0

    def hardening_modulus_full(self, gamma_max=0.3):
        """Secant h_com of the full relation (7), (9), (19) between first slip and γ_max/Δ0 (24).

        [q^N/p(γ_max) − q*N_com/p]/(γ^p/Δ0); 3.09 … 3.12 for glass and γ_max/Δ0
        from 0.1 to 0.3 (the seed's (25): h_com ≃ 3.1).
        """
        return (self.normal_shear_ratio_at(gamma_max) - self.qN_com) / self.plastic_shear(gamma_max)

    # --- §2.2.8 potential --------------------------------------------------------
    @cached_property
    def kappa1(self):
        """κ1 = −2β/h_com."""
        return -2.0 * self.beta / self.h_com

    @cached_property
    def kappa2(self):
        """κ2 = 2βξ/h_com."""
        return 2.0 * self.beta * self.xi / self.h_com

    def dilatancy_ratio(self, stress_ratio):
        """dΔ^p/dγ^p = (2β/h_com)(q/p − ξ), (33) with (29); negative: dilation."""
        return 2.0 * self.beta / self.h_com * (np.asarray(stress_ratio) - self.xi)

    def potential_q(self, p, p_hat):
        """q on the potential curve through the first-yield point (p̂, ξp̂):

        q = (ξ + κ2/(κ1 − 1)) p̂^{1−κ1} p^{κ1} − κ2/(κ1 − 1) p   (§2.2.8).
        """
        k1, k2 = self.kappa1, self.kappa2
        p = np.asarray(p, dtype=float)
        return (self.xi + k2 / (k1 - 1.0)) * p_hat ** (1.0 - k1) * p**k1 - k2 / (k1 - 1.0) * p

    def potential(self, q, p, p_hat):
        """g = q − (ξ + κ2/(κ1−1)) p̂^{1−κ1} p^{κ1} + κ2/(κ1−1) p; g = 0 on the curve (§2.2.8).

        The curves satisfy dq/dp = κ1 q/p + κ2 = −dΔ^p/dγ^p (31): in the seed's
        (p, q) with (Δ^p, γ^p), which are not work conjugate (t:dE = p dΔ +
        (8/3) q dγ), so g fixes the *ratio* of plastic volume to plastic shear
        increments; that ratio is all the calibration uses.
        """
        return np.asarray(q, dtype=float) - self.potential_q(p, p_hat)


# --------------------------------------------------------------------------- scale and elasticity
def isotropic_volume_strain(pressure, shear_modulus, nu, coordination_number, solid_fraction):
    """Δ0 from (6): p = k v M Δ0^{3/2}/(πD²), M = 2GD²/[9√3(1 − ν)] (4).

    Δ0 = [9√3 π (1 − ν) p / (2 k v G)]^{2/3}; independent of the diameter D.
    """
    if min(pressure, shear_modulus, coordination_number, solid_fraction) <= 0.0:
        raise ValueError("pressure, shear modulus, coordination number and solid "
                         "fraction must be > 0")
    return (9.0 * SQRT3 * math.pi * (1.0 - nu) * pressure
            / (2.0 * coordination_number * solid_fraction * shear_modulus)) ** (2.0 / 3.0)


def aggregate_elastic_moduli(pressure, delta0, nu):
    """Tangent moduli of the aggregate at the isotropic state (average strain: upper bounds).

    From (6), (9) and (11) at γ → 0 (not written out in the seed):
    K = dp/dΔ = (3/2) p/Δ0; q^N/p → (9/5) γ/Δ0 (the series of (9)), q^T = κ q^N,
    and q = 2G_agg γ for isotropic elasticity (q, γ both halves of the
    axial-lateral differences), so G_agg = (9/10)(1 + κ) p/Δ0 =
    (9/10)(5 − 4ν)/(2 − ν) p/Δ0.  Hence ν_agg = ν/(2(5 − 3ν)), E = 9KG/(3K + G).
    Returns dict K, G, E, nu (Pa; nu dimensionless).
    """
    K = 1.5 * pressure / delta0
    G = 0.9 * (1.0 + tangential_normal_ratio(nu)) * pressure / delta0
    return {"K": K, "G": G, "E": 9.0 * K * G / (3.0 * K + G),
            "nu": (3 * K - 2 * G) / (2 * (3 * K + G))}


def drucker_prager_friction_from_yield_ratio(xi):
    """α of the cone √J2 + α(σ_m − H) = 0 (H = 0) giving the seed's q/p = ξ in triaxial compression.

    σ_lat = −p0, σ_ax = −p0 − Δ: √J2 = Δ/√3, p = p0 + Δ/3 and the seed's
    q = −(t33 − t11)/2 = Δ/2, so √J2 = (2/√3) q and α = √J2/p = 2ξ/√3.
    (With the soil-mechanics q' = Δ = 2q it would read α = q'/(√3 p).)
    """
    return 2.0 * xi / SQRT3


# --------------------------------------------------------------------------- calibration
def _alpha_max(alpha_star):
    b = math.sqrt(1.0 - alpha_star**2)
    return (1.0 + 2.0 * b * alpha_star) / (alpha_star + 2.0 * b)


def calibrate_nikolaevskii(mu_grain, nu_grain, shear_modulus_grain=29.0e9,
                           confining_pressure=100.0e3,
                           coordination_number=6.0, solid_fraction=0.64, alpha0_rule="matching",
                           exact_slip_angle=False, beta=BETA_SMALL_STRAIN, ep_star=None,
                           viscosity=None):
    """Map grain properties to ``[material]`` keys of the Nikolaevskii model (variant "hardening").

    mu_grain, nu_grain: interparticle friction μ (< 1) and grain Poisson ratio ν;
    shear_modulus_grain: grain G (Pa; default 29 GPa, soda-lime glass);
    confining_pressure: isotropic pressure p (Pa, > 0) at which the packing is
    calibrated; coordination_number k and solid_fraction v (defaults 6 and
    0.64, a dense random packing: not from the seeds) enter only the strain
    scale Δ0 (6), hence E and e_p*.  alpha0_rule: ``"matching"`` (default) or
    ``"first_slip"`` (see the mapping text); exact_slip_angle: see
    :func:`slip_ratios`; beta: the (32) coefficient; ep_star: if given (> 0),
    used instead of the micromechanical estimate; viscosity (Pa·s): copied to
    the result if given (not a grain property).

    Returns a dict:
    ``material``: NikolaevskiiConfig keys (variant, E, nu, H, alpha0,
    alpha_star, phi0_deg, ep_star [, viscosity]); ``micromechanics``: the
    closed-form values and the derived continuum quantities; ``mapping``: text
    describing every mapping and its assumptions; ``warnings``: list of str.
    Raises ValueError where no valid hardening-variant parameter set follows.
    """
    if not 0.0 < mu_grain < 1.0:
        raise ValueError(f"mu_grain = {mu_grain!r} must lie in (0, 1) (φ0 = arctan μ < 45°)")
    if not -1.0 < nu_grain < 0.5:
        raise ValueError(f"nu_grain = {nu_grain!r} must lie in (−1, 0.5)")
    if alpha0_rule not in ("matching", "first_slip"):
        raise ValueError(f"alpha0_rule = {alpha0_rule!r} is not one of ['matching', 'first_slip']")
    warnings = []
    s = FrictionalSpheres(mu_grain, nu_grain, exact_slip_angle=exact_slip_angle, beta=beta)
    delta0 = isotropic_volume_strain(confining_pressure, shear_modulus_grain, nu_grain,
                                     coordination_number, solid_fraction)
    el = aggregate_elastic_moduli(confining_pressure, delta0, nu_grain)

    phi0 = math.atan(mu_grain)
    alpha_star = math.sin(2.0 * phi0)               # = 2μ/(1 + μ²)
    alpha_y = drucker_prager_friction_from_yield_ratio(s.xi)
    slope = -3.0 * s.beta / (4.0 * s.h_com)          # Λ_m(α) = slope·(α − α_y)
    a_max = _alpha_max(alpha_star)

    def lam_N(a):
        return float(dilatancy_rate(a, alpha_star))

    if alpha0_rule == "first_slip":
        alpha0 = alpha_y
        if alpha0 < alpha_star:
            raise ValueError(
                f"alpha0_rule='first_slip': α0 = 2ξ/√3 = {alpha0:.4g} < α* = sin 2φ0 = "
                f"{alpha_star:.4g}; the hardening variant needs α* ≤ α0 (Λ(α0) < 0 would "
                f"contract, χ stays 0). Use alpha0_rule='matching'")
    elif alpha_y < alpha_star:
        if slope * (a_max - alpha_y) >= lam_N(a_max):
            raise ValueError(f"the micromechanical dilatancy line does not meet (4.3) below "
                             f"α_max = {a_max:.4g}; use ep_star/alpha0 by hand")
        alpha0 = scipy.optimize.brentq(lambda a: lam_N(a) - slope * (a - alpha_y), alpha_star,
                                       a_max, xtol=1e-14)
    else:
        alpha0 = alpha_y
        warnings.append(f"2ξ/√3 = {alpha_y:.4g} ≥ α* = {alpha_star:.4g}: the grain-scale "
                        f"dilatancy line lies below (4.3) for α ≥ 2ξ/√3; α0 = 2ξ/√3 (first "
                        "slip) is used")
    if alpha0 > a_max:
        raise ValueError(f"α0 = {alpha0:.4g} exceeds the largest α for which (4.3) is "
                         f"real, {a_max:.4g}")
    Lam0 = lam_N(alpha0)
    ep_micro = 2.0 * delta0 * (alpha0 - alpha_star) * Lam0 / s.h_com
    if ep_star is None:
        if ep_micro > 0.0:
            ep_star_used = ep_micro
        else:
            ep_star_used = delta0
            warnings.append("α0 = α*: no dilatancy, e_p* is irrelevant; e_p* = Δ0 is returned")
    else:
        if ep_star <= 0.0:
            raise ValueError(f"ep_star = {ep_star!r} must be > 0")
        ep_star_used = float(ep_star)
    if alpha_y < alpha_star:
        warnings.append(f"first slip 2ξ/√3 = {alpha_y:.4g} lies below α* = sin 2φ0 = "
                        f"{alpha_star:.4g}: the grain model (zero dilatancy at first slip) and "
                        f"(4.3) (zero dilatancy at α*) disagree on the friction of isochoric flow")
    if ep_star is None and ep_star_used < 1e-4:
        warnings.append(f"e_p* = {ep_star_used:.3g} is of the grain-scale strain scale Δ0 = "
                        f"{delta0:.3g}; sands reach the critical state at e_p* ~ 1e-2 (contact "
                        f"loss and rearrangement, outside the grain model); pass "
                        "ep_star to override")

    material = {
        "variant": "hardening",
        "E": el["E"],
        "nu": el["nu"],
        "H": 0.0,
        "alpha0": alpha0,
        "alpha_star": alpha_star,
        "phi0_deg": math.degrees(phi0),
        "ep_star": ep_star_used,
    }
    if viscosity is not None:
        material["viscosity"] = float(viscosity)
    micro = {
        "mu_hat": s.mu_hat, "rho": s.rho, "rho_tilde": s.rho_tilde,
        "gamma_com": s.gamma_com, "delta_com": s.delta_com,
        "gamma_ext": s.gamma_ext, "delta_ext": s.delta_ext,
        "qN_com": s.qN_com, "qT_com": s.qT_com, "qN_ext": s.qN_ext, "qT_ext": s.qT_ext,
        "xi": s.xi, "xi_ext": s.xi_ext, "R": s.R, "J": s.J, "h_com": s.h_com, "h_ext": s.h_ext,
        "beta": s.beta, "kappa1": s.kappa1, "kappa2": s.kappa2,
        "delta0": delta0, "K_agg": el["K"], "G_agg": el["G"],
        "alpha_first_slip": alpha_y,
        "alpha_first_slip_ext": drucker_prager_friction_from_yield_ratio(s.xi_ext),
        "dilatancy_slope": slope, "Lambda0": Lam0, "ep_star_micro": ep_micro,
        "hardening_rate": s.h_com / (2.0 * delta0),
    }
    inputs = {"mu_grain": mu_grain, "nu_grain": nu_grain,
              "shear_modulus_grain": shear_modulus_grain,
              "confining_pressure": confining_pressure, "coordination_number": coordination_number,
              "solid_fraction": solid_fraction, "alpha0_rule": alpha0_rule,
              "exact_slip_angle": exact_slip_angle}
    return {"material": material, "micromechanics": micro, "inputs": inputs,
            "mapping": _mapping_text(material, micro, inputs, ep_star is not None),
            "warnings": warnings}


def _mapping_text(m, mi, inp, ep_given):
    slip = ("exact first-slip angle cot 2θ* = ∓μ̂" if inp["exact_slip_angle"]
            else "first slip at θ = 45° as in the seed (§2.2.3)")
    rule = inp["alpha0_rule"]
    lines = [
        "Mapping grain properties -> Nikolaevskii hardening model (seeds: "
        "micromechanics-frictional-spheres [MS], nikolaevskii-1975 [N]).",
        "Conventions: [MS] q = (σ_ax − σ_lat)/2 (half the deviator), p mean pressure, γ = "
        "(ε_lat − ε_ax)/2, compression positive; the model: √J2 + α(σ_m − H) = 0, tr dε^p = Λ dγ, "
        "dγ = √(2 de^p:de^p), tension positive.",
        f"1. φ0 = arctan μ = {m['phi0_deg']:.4g}°, α* = sin 2φ0 = 2μ/(1+μ²) = "
        f"{m['alpha_star']:.4g}  "
        "[N §4, (4.2)/(4.3): φ0 the friction angle between two particles; taking tan φ0 = μ is the "
        "identification of that angle with the contact friction].",
        f"2. Yield ratio ξ = {mi['xi']:.4g} [MS (28), {slip}] -> first-slip cone friction "
        f"α_y = 2ξ/√3 = {mi['alpha_first_slip']:.4g}: the cone through the [MS] "
        "first-yield point in triaxial compression (σ_lat = −p0, σ_ax = −p0 − Δ: √J2 = Δ/√3 = "
        f"(2/√3)q, α = √J2/p). A cone cannot hold the compression/extension asymmetry: "
        f"extension gives {mi['alpha_first_slip_ext']:.4g}. (Exact in triaxial compression; no "
        "modelling choice beyond using compression.)",
        f"3. Hardening and dilatancy on the grain scale [MS (29), (32), (33)]: q/p = ξ + "
        f"h_com γ^p/Δ0 (h_com = 5𝓡/3 = {mi['h_com']:.4g}), Δ^p/Δ0 = β(γ^p/Δ0)² (β = "
        f"{mi['beta']:.4g}). In the model's "
        "measures (dγ = (4/√3) dγ^p_[MS], tr dε^p = −dΔ^p, α = (2/√3) q/p at fixed p): "
        f"Λ_m(α) = −(3β/(4h_com))(α − α_y) = {mi['dilatancy_slope']:.4g}(α − α_y) and "
        f"dα/dγ = h_com/(2Δ0) = {mi['hardening_rate']:.4g}. This is the [MS] potential function "
        "(§2.2.8) expressed as a dilatancy rate (only the ratio dΔ^p/dγ^p of the "
        "potential is used).",
    ]
    if rule == "first_slip":
        lines.append(
            f"4. α0 = α_y = {m['alpha0']:.4g} (alpha0_rule='first_slip': the initial yield "
            "of the model is the [MS] first slip). Λ(α) is (4.3) with α* of 1., not the [MS] Λ_m.")
    else:
        lines.append(
            f"4. α0 = {m['alpha0']:.4g} (alpha0_rule='matching', MODELLING CHOICE, in "
            "neither seed): the state where the grain-scale dilatancy line Λ_m(α) of 3. meets "
            f"Nikolaevskii's stress–dilatancy relation (4.3) Λ(α; α*) on [α*, α_max]; there Λ = "
            f"{mi['Lambda0']:.4g}. Reason: [MS] has "
            "friction rising with dilation from first slip (zero dilatancy at α_y), the "
            "model's dense branch (4.4) has friction falling with dilation to α* (zero dilatancy "
            "at α*); the matching state is where both give the same (α, Λ), taken as the model's "
            "initial (peak) state. α0 = α_y itself is not allowed when α_y < α* (Λ(α_y) < 0, "
            "contraction; the config requires α* ≤ α0).")
    if ep_given:
        lines.append(f"5. e_p* = {m['ep_star']:.4g} given by the caller (not calibrated).")
    else:
        lines.append(
            f"5. e_p* = 2Δ0(α0 − α*)Λ(α0)/h_com = {m['ep_star']:.4g} (MODELLING CHOICE): "
            "the slope of α(χ) (4.4) is set so that at α0 the model's |dα/dγ| = ((α0 − "
            "α*)/e_p*)Λ(α0) equals the [MS] hardening rate h_com/(2Δ0) (the magnitude; the model "
            "softens where the grains harden). Through Δ0 ∝ p^{2/3} this makes e_p* a function of "
            "pressure as [N §1] allows.")
    lines += [
        f"6. E = {m['E']:.4g} Pa, ν = {m['nu']:.4g}: tangent moduli of the packing at p = "
        f"{inp['confining_pressure']:.4g} Pa from [MS] (6), (9), (11) at γ → 0 (derived "
        "here, not printed in [MS]): K = 1.5 p/Δ0, G = 0.9(5−4ν)/(2−ν) p/Δ0, ν_agg = ν/(2(5−3ν)); "
        f"Δ0 = [9√3π(1−ν)p/(2kvG)]^{{2/3}} = {mi['delta0']:.4g} with k = "
        f"{inp['coordination_number']:g}, v = {inp['solid_fraction']:g} (defaults not from the "
        f"seeds) and grain G = {inp['shear_modulus_grain']:.4g} Pa. Average-strain (Voigt) moduli "
        "are upper bounds; the model keeps them constant although they scale as p^{1/3} "
        "(modelling choice).",
        "7. H = 0: Hertz–Mindlin contacts carry no adhesion [MS §2.1.2].",
    ]
    return "\n".join(lines)


def format_calibration(result) -> str:
    """Short table of the grain-scale values, the ``[material]`` keys and the mapping text."""
    mi, m = result["micromechanics"], result["material"]
    inp = result["inputs"]
    rows = [
        ("μ̂ (5)", mi["mu_hat"]), ("γ*_com/Δ0 (13)", mi["gamma_com"]),
        ("Δ*_com/Δ0 (14)", mi["delta_com"]),
        ("γ*_ext/Δ0 (15)", mi["gamma_ext"]), ("Δ*_ext/Δ0 (16)", mi["delta_ext"]),
        ("q*N_com/p (22)", mi["qN_com"]), ("q*T_com/p (23)", mi["qT_com"]),
        ("yield ratio ξ (28)", mi["xi"]), ("𝓡 (App. B)", mi["R"]), ("h_com (24)", mi["h_com"]),
        ("h_ext", mi["h_ext"]), ("β (32)", mi["beta"]), ("κ1, potential", mi["kappa1"]),
        ("κ2, potential", mi["kappa2"]), ("Δ0 (6)", mi["delta0"]),
        ("α first slip 2ξ/√3", mi["alpha_first_slip"]),
    ]
    out = [f"Grain-scale calibration: μ = {inp['mu_grain']:g}, ν = {inp['nu_grain']:g}, "
           f"G = {inp['shear_modulus_grain']:.4g} Pa, p = {inp['confining_pressure']:.4g} Pa", ""]
    w = max(len(r[0]) for r in rows)
    out += [f"  {name:<{w}}  {val: .4g}" for name, val in rows]
    out += ["", "[material]"]
    for k, v in m.items():
        # full precision: the loader checks alpha_star = sin 2 phi0_deg to 1e-6, which two
        # values rounded to 6 digits can miss
        out.append(f'{k} = "{v}"' if isinstance(v, str) else f"{k} = {v!r}")
    out += ["", result["mapping"]]
    if result["warnings"]:
        out += [""] + [f"warning: {w_}" for w_ in result["warnings"]]
    return "\n".join(out)
