"""Perzyna-regularized Nikolaevskii model: work-hardening Coulomb-type medium.

Seed: "Strain and work-hardening in a Coulomb-type granular medium" (Nikolaevskii, Syrnikov and
Shaskol'skaya, 1975).  Small strain, tension positive, stresses in Pa.

* Hooke's law (E, ν) on top of an initial stress σ0 of the problem: ``σ = σ0 + C:(ε − ε^p)``.
* Yield (1.1): ``f = √J2 + α (σ_m − H)``; adhesion H (Pa), friction α.
* Flow (1.3): ``dε^p = dγ (s/(2√J2) + Λ/3 I)``, dilatancy rate Λ (Λ = α associated).
* Perzyna regularization: ``dγ/dt = ⟨f⟩/η``, viscosity η (Pa·s); η → 0 is rate independent.

Variants (``material.variant``): ``"hardening"`` (dense sand): α = α0 + (α* − α0) χ (4.4),
χ = e_p/e_p* ∈ [0, 1], e_p = tr ε^p (dilation positive), Λ(α) = b − √(1 + 2bα* − (α* + 2b) α)
(4.3), b = √(1 − α*²), α* = sin 2φ0 if φ0 is given; semi-explicit (α, Λ from the start of the
step); requires α0 ≥ α*.  ``"constant_angles"`` (verification): φ, ψ mapped to α, Λ by (2.2),
(2.4); optional adhesion softening H = max(H0 − h_s γ^p, H_res).

History variables (quadrature points): the plastic strain ε^p (3×3) and γ^p.

Derivation and design notes: docs/models.md.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

from fenicsgran.schema import bounds, require, ConfigError, SetBy
from fenicsgran import analytic
from .base import FlowingLaw, SmallStrainMaterial
from .cone import ConeReturn, perzyna_cone_return, drucker_prager_yield, mean_stress, sqrt_J2
from .ops import NUMPY


_HARDENING = {"variant": ("hardening",)}
_CONSTANT_ANGLES = {"variant": ("constant_angles",)}
"""Keys of one variant only: given for the other variant they are refused (not silently unused)."""


def _alpha_star_of(phi0_deg: float) -> float:
    """α* = sin 2φ0 of the particle friction angle φ0 (deg; seed, after (4.3))."""
    return math.sin(2 * math.radians(phi0_deg))


@dataclass
class NikolaevskiiConfig:
    """``[material]`` keys of the Nikolaevskii–Perzyna model (SI units)."""

    variant: str = bounds(choices=("hardening", "constant_angles"), default="hardening")
    E: float = bounds(0.0, lo_open=True, default=50.0e6, doc="Young's modulus, Pa")
    nu: float = bounds(-1.0, 0.5, lo_open=True, hi_open=True, default=0.3, doc="Poisson ratio")
    viscosity: float = bounds(0.0, lo_open=True, default=1.0e5,
                              doc="Perzyna viscosity η, Pa·s (η → 0: rate independent)")
    H: float = bounds(0.0, default=0.0, doc="adhesion H, Pa (apex of the cone at σ_m = H)")
    # hardening variant (4.3), (4.4)
    alpha0: float = bounds(0.0, 1.5, lo_open=True, default=0.80, doc="initial friction α(χ=0)",
                           only_for=_HARDENING)
    alpha_star: float = bounds(0.0, 1.0, lo_open=True, hi_open=True, default=0.72,
                               doc="critical-state friction α* (Λ(α*) = 0)", only_for=_HARDENING,
                               set_by=SetBy("phi0_deg", _alpha_star_of,
                                            "α* = sin 2φ0"))
    phi0_deg: float = bounds(0.0, 45.0, hi_open=True, default=0.0,
                             doc="particle friction angle φ0, deg; if > 0, α* = sin 2φ0",
                             only_for=_HARDENING)
    ep_star: float = bounds(0.0, lo_open=True, default=0.01,
                            doc="plastic volume strain e_p* at the critical state (dilation > 0)",
                            only_for=_HARDENING)
    # constant-angle variant (2.2), (2.4)
    phi_deg: float = bounds(0.0, 90.0, lo_open=True, hi_open=True, default=30.0,
                            doc="plane-strain friction angle φ, deg", only_for=_CONSTANT_ANGLES)
    psi_deg: float = bounds(-90.0, 90.0, lo_open=True, hi_open=True, default=0.0,
                            doc="plane-strain dilatancy angle ψ, deg (−φ ≤ ψ ≤ φ; ψ < 0: a "
                                "contracting, loose material, Λ < 0)",
                            only_for=_CONSTANT_ANGLES)
    cone_match: str = bounds(choices=("plane_strain", "triaxial_compression"),
                             default="plane_strain",
                             doc="how phi_deg, psi_deg map to α, Λ: seed (2.2)/(2.4), or "
                                 "Mohr–Coulomb on the compression meridian "
                                 "(α = 2√3 sin φ/(3 − sin φ))", only_for=_CONSTANT_ANGLES)
    softening: float = bounds(0.0, default=0.0, doc="adhesion softening modulus h_s = −dH/dγ^p, Pa",
                              only_for=_CONSTANT_ANGLES)
    H_residual: float = bounds(0.0, default=0.0, doc="residual adhesion, Pa",
                               only_for=_CONSTANT_ANGLES)

    def flowing_limit_keys(self) -> frozenset:
        """The keys the flowing limit (``NikolaevskiiPerzyna.flowing_limit``) reads: the
        viscosity and the adhesion, with α* (or φ0, and α0 its bound) of the hardening variant, or
        the constant-angle cone (φ, ψ, its match, the softened adhesion); the elasticity (E, ν)
        and the hardening's ε*ᵖ are not."""
        keys = {"variant", "viscosity", "H"}
        if self.variant == "constant_angles":
            return frozenset(keys | {"phi_deg", "psi_deg", "cone_match", "softening", "H_residual"})
        return frozenset(keys | {"alpha_star", "phi0_deg", "alpha0"})

    def validate(self):
        """Require |ψ| ≤ φ (ψ ≥ 0 with the triaxial-compression match) and H_res ≤ H (constant
        angles), or α* ≤ α0 ≤ the root bound of (4.3) with Λ(α0) ≤ α0 (hardening)."""
        if self.variant == "constant_angles":
            require(abs(self.psi_deg) <= self.phi_deg,
                    f"material.psi_deg = {self.psi_deg!r} is outside the allowed range "
                    f"[-{self.phi_deg!r}, {self.phi_deg!r}] (|ψ| ≤ material.phi_deg)")
            require(self.psi_deg >= 0.0 or self.cone_match == "plane_strain",
                    f"material.psi_deg = {self.psi_deg!r}: a contracting cone (ψ < 0) needs "
                    "material.cone_match = \"plane_strain\" (the map (2.2), (2.4))")
            require(self.H_residual <= self.H,
                    f"material.H_residual = {self.H_residual!r} must not exceed "
                    f"material.H = {self.H!r}")
        else:
            a_star = self.critical_friction
            a_max = (1 + 2 * _b(a_star) * a_star) / (a_star + 2 * _b(a_star))
            a_work = dissipative_friction_bound(a_star)
            require(a_star <= self.alpha0 <= min(a_max, a_work),
                    f"material.alpha0 = {self.alpha0!r} is outside the allowed range "
                    f"[{a_star:.4g}, {min(a_max, a_work):.4g}] (α* ≤ α0 for a dilating dense "
                    + ("sand; the root of (4.3) must be real)" if a_max <= a_work else
                       f"sand; above {a_work:.4g} the dilatancy rate Λ(α0) of (4.3) exceeds "
                       "α0 and the plastic work (α − Λ)p + αH of the flow rule (1.3) is "
                       "negative at p > αH/(Λ − α))"))

    @property
    def critical_friction(self) -> float:
        """α* (from φ0 when given: α* = sin 2φ0, seed after (4.3))."""
        if self.phi0_deg > 0.0:
            return _alpha_star_of(self.phi0_deg)
        return self.alpha_star


def _b(alpha_star):
    """b = √(1 − α*²) of (4.3) (corrected OCR: Λ(α*) = 0)."""
    return math.sqrt(1.0 - alpha_star**2)


def dissipative_friction_bound(alpha_star: float) -> float:
    """The friction α at which Λ(α) of (4.3) reaches α, α = (√(5α*² + 8bα*) − α*)/2.

    On the cone the plastic power of the flow rule (1.3) is dγ[(α − Λ)p + αH]: without adhesion
    it is negative once Λ > α, with adhesion once p > αH/(Λ − α).  (4.3) crosses Λ = α only for
α* < √((5 − √5)/10) = 0.5257 (φ0 < 15.86°), where the root equals b:
    the root of the squared equation is a crossing only where it is ≤ b (the square root of
    (4.3) is b − Λ ≥ 0); above, Λ < α up to the root bound, and the bound is ∞.  The
    constant-angle variant's |ψ| ≤ φ is the same requirement."""
    b = _b(alpha_star)
    root = 0.5 * (math.sqrt(5 * alpha_star**2 + 8 * b * alpha_star) - alpha_star)
    return root if root <= b else math.inf


def dilatancy_rate(alpha, alpha_star, ops=NUMPY):
    """Λ(α) = b − √(1 + 2bα* − (α* + 2b)α), b = √(1 − α*²)   (seed (4.3))."""
    b = _b(alpha_star)
    return b - ops.sqrt(ops.maximum(1 + 2 * b * alpha_star - (alpha_star + 2 * b) * alpha, 0.0))


def friction_hardening(chi, alpha0, alpha_star):
    """α(χ) = α0 + (α* − α0) χ   (seed (4.4))."""
    return alpha0 + (alpha_star - alpha0) * chi


class NikolaevskiiPerzyna(SmallStrainMaterial):
    """Perzyna-regularized Nikolaevskii model (see module docstring)."""

    name = "nikolaevskii"
    config = NikolaevskiiConfig
    history = {"eps_p": (3, 3), "gamma_p": ()}
    """History variables at the quadrature points and their shapes."""

    def __init__(self, cfg: NikolaevskiiConfig):
        super().__init__(cfg)
        E, nu = cfg.E, cfg.nu
        self.K = E / (3 * (1 - 2 * nu))   # bulk modulus, Pa
        self.G = E / (2 * (1 + nu))       # shear modulus, Pa
        self.alpha_star = cfg.critical_friction
        if cfg.variant == "constant_angles":
            if cfg.cone_match == "triaxial_compression":
                self.alpha_const = float(analytic.triaxial_compression_cone(cfg.phi_deg))
                self.Lambda_const = (float(analytic.triaxial_compression_cone(cfg.psi_deg))
                                     if cfg.psi_deg else 0.0)
            else:
                self.alpha_const, self.Lambda_const = analytic.nikolaevskii_parameters_from_angles(
                    cfg.phi_deg, cfg.psi_deg)

    @property
    def poisson_ratio(self) -> float:
        """Elastic Poisson ratio ν (used by the Rudnicki–Rice prediction)."""
        return self.cfg.nu

    @property
    def shear_modulus(self) -> float:
        """G = E/(2(1 + ν)), Pa."""
        return self.G

    @property
    def wave_modulus(self) -> float:
        """P-wave (constrained) modulus E(1 − ν)/((1 + ν)(1 − 2ν)), Pa.

        A stiffness scale (penalties)."""
        E, nu = self.cfg.E, self.cfg.nu
        return E * (1 - nu) / ((1 + nu) * (1 - 2 * nu))

    def cone_at_rest(self):
        """(α, H) of the initial cone √J2 + α(σ_m − H) = 0 (Pa)."""
        a = self.alpha_const if self.cfg.variant == "constant_angles" else self.cfg.alpha0
        return a, self.cfg.H

    def simple_shear_limit_ratio(self) -> float:
        """τ/σ at the limit state of constrained simple shear of the initial material.

        Seed (5.5): k = cos ψ sin φ / (1 − sin ψ sin φ) with the plane-strain
        angles (2.2), (2.4) of the initial α, Λ (cohesionless).  A layer on a
        slope α starts to flow when tan α exceeds k.
        """
        if self.cfg.variant == "constant_angles":
            a, L = self.alpha_const, self.Lambda_const
        else:
            a = self.cfg.alpha0
            L = float(dilatancy_rate(a, self.alpha_star))
        # sin φ (2.2) and sin ψ (2.4) themselves, not through the angles: a steep cone
        # (α > 1, e.g. φ > 42.2° on the triaxial-compression match) has sin φ > 1 and no
        # plane-strain angle, yet its constrained simple shear has a limit (k = α at Λ = 0).
        sphi = a * math.sqrt(3 * (3 - L**2)) / (3 - a * L)
        spsi = L * math.sqrt(3 / (3 - L**2))
        return math.sqrt(1 - spsi**2) * sphi / (1 - spsi * sphi)

    # --- hardening laws -------------------------------------------------
    def friction_and_dilatancy(self, eps_p, gamma_p, ops=NUMPY):
        """(α, Λ) at a history state (4.3)/(4.4), or the constants of (2.2)/(2.4)."""
        if self.cfg.variant == "constant_angles":
            return self.alpha_const, self.Lambda_const
        chi = ops.minimum(ops.maximum(ops.tr(eps_p) / self.cfg.ep_star, 0.0), 1.0)
        alpha = friction_hardening(chi, self.cfg.alpha0, self.alpha_star)
        return alpha, dilatancy_rate(alpha, self.alpha_star, ops)

    def adhesion(self, gamma_p, ops=NUMPY):
        """H(γ^p) = max(H0 − h_s γ^p, H_res) (Pa); constant without softening."""
        c = self.cfg
        if c.variant != "constant_angles" or c.softening == 0.0:
            return c.H
        return ops.maximum(c.H - c.softening * gamma_p, c.H_residual)

    def softening_modulus(self, gamma_p, ops=NUMPY):
        """h_s where the adhesion is still softening, else 0 (Pa)."""
        c = self.cfg
        if c.variant != "constant_angles" or c.softening == 0.0:
            return 0.0
        return ops.where(ops.gt(c.H - c.softening * gamma_p, c.H_residual), c.softening, 0.0)

    def hardening_modulus(self, sigma, eps_p, gamma_p, strength=1.0, ops=NUMPY):
        """Rudnicki–Rice's plastic modulus h of the state (Pa): P:dσ = h dγ along plastic flow.

        With f = √J2 + α(σ_m − H) (1.1) and P = ∂f/∂σ, the consistency df = 0 of the
        rate-independent law (and of the Perzyna law at a steady overstress) gives
        P:dσ = −(∂f/∂α dα/dγ + ∂f/∂H dH/dγ) dγ, so

        * constant angles: h = −α h_s while the adhesion softens (H > H_res), else 0;
        * hardening variant: dα/dγ = (α* − α0) Λ/e_p* from (4.4) with tr dε^p = Λ dγ (1.3),
          so h = −(σ_m − H)(α* − α0) Λ/e_p* while 0 ≤ χ < 1, else 0.  On the cone σ_m < H and,
          dilating (Λ > 0, α0 > α*), h < 0: the friction softens to α*.

        σ (Pa) and the history ε^p, γ^p are those of the state; Λ is the state's, Λ(α(ε^p)).
        ``strength`` scales α as in :meth:`update`.  h is what Rudnicki–Rice's
        ``critical_hardening`` (:func:`fenicsgran.analytic.rudnicki_rice_critical_hardening`,
        h_crit/G) is compared with: a band can form once h ≤ h_crit.
        """
        c = self.cfg
        if c.variant == "constant_angles":
            return -strength * self.alpha_const * self.softening_modulus(gamma_p, ops)
        e_p = ops.tr(eps_p)
        _, Lam = self.friction_and_dilatancy(eps_p, gamma_p, ops)
        d_alpha = strength * (self.alpha_star - c.alpha0) * Lam / c.ep_star
        h = -(mean_stress(sigma, ops) - c.H) * d_alpha
        hardening = ops.And(ops.gt(c.ep_star, e_p), ops.le(0.0, e_p))   # 0 ≤ χ < 1
        return ops.where(hardening, h, 0.0 * e_p)

    def flowing_limit(self) -> FlowingLaw:
        """The critical state: yield (1.1) at α = α*, Λ(α*) = 0 (4.3) — isochoric — with the
        Perzyna overstress f = η γ̇: √J2 = α*(p + H) + η γ̇ (p = −σ_m, Pa).

        The hardening variant reaches it at χ = 1 (4.4); the constant-angle variant flows on its
        own cone (α of (2.2), the residual adhesion once softened) and must be isochoric (ψ = 0).
        """
        c = self.cfg
        if c.variant == "constant_angles":
            require(c.psi_deg == 0.0, f"material.psi_deg = {c.psi_deg!r}: the flowing (critical) "
                                      "state is isochoric; use psi_deg = 0 or the hardening "
                                      "variant")
            adhesion = c.H_residual if c.softening > 0.0 else c.H
            return FlowingLaw(friction=self.alpha_const, adhesion=adhesion, viscosity=c.viscosity,
                              density=None, origin="nikolaevskii: (1.1) on the constant-angle cone "
                                                   "(2.2) with ψ = 0, Perzyna overstress")
        return FlowingLaw(friction=self.alpha_star, adhesion=c.H, viscosity=c.viscosity,
                          density=None,
                          origin="nikolaevskii: (1.1) at α = α*, Λ(α*) = 0 (4.3), χ = 1 (4.4); "
                                 "Perzyna overstress")

    stable_step_rule = ("η/Δt ≥ 2α(h_s + K max(0, −Λ)): raise material.viscosity, or lower "
                        "material.softening")

    def max_stable_dt(self) -> float:
        """Largest step that keeps the Perzyna return well posed (s): η/Δt ≥ 2α(h_s + K Λ⁻),
        Λ⁻ = max(0, −Λ).

        The return's multiplier dγ divides by αKΛ − α h_s + η/Δt (apex) and by G plus that
        (cone, ``cone.py``).  Two things lower it: the softening of the adhesion (h_s), and the
        compaction of a contracting cone (Λ < 0: the plastic compaction relaxes the mean
        stress, which raises f).  Only η/Δt raises it.  Below zero the return gives dγ < 0 (an
        overstress of the wrong sign); the bound keeps it at η/Δt/2 at least.  The step
        controller respects it.  The hardening variant (semi-explicit friction softening,
        Λ ≥ 0 since α ≥ α*) needs no bound.
        """
        c = self.cfg
        if c.variant != "constant_angles":
            return math.inf
        weakening = c.softening + self.K * max(0.0, -self.Lambda_const)
        if weakening == 0.0:
            return math.inf
        return 0.5 * c.viscosity / (self.alpha_const * weakening)

    # --- the update -----------------------------------------------------
    def _return(self, sigma_trial, alpha, Lam, gamma_p, viscous_modulus, ops):
        """Cone return with H = max(H_n − h_s dγ, H_res) exact within the step.

        Softening all through the step is used where it stays above the residual
        adhesion; otherwise the step ends on the residual cone (H = H_res, no
        softening term), which is the other linear piece of the same law.
        """
        H = self.adhesion(gamma_p, ops)
        c = self.cfg
        if c.variant != "constant_angles" or c.softening == 0.0:
            return perzyna_cone_return(sigma_trial, alpha, Lam, H, self.K, self.G, viscous_modulus,
                                       ops=ops)
        h_s = self.softening_modulus(gamma_p, ops)
        soft = perzyna_cone_return(sigma_trial, alpha, Lam, H, self.K, self.G, viscous_modulus,
                                   softening=h_s, ops=ops)
        resid = perzyna_cone_return(sigma_trial, alpha, Lam, c.H_residual, self.K, self.G,
                                    viscous_modulus, ops=ops)
        use_soft = ops.gt(H - h_s * soft.dgamma, c.H_residual)
        pick = lambda a, b: ops.where(use_soft, a, b)  # noqa: E731
        return ConeReturn(sigma=pick(soft.sigma, resid.sigma),
                          deps_p=pick(soft.deps_p, resid.deps_p),
                          dgamma=pick(soft.dgamma, resid.dgamma),
                          f_trial=pick(soft.f_trial, resid.f_trial),
                          apex=soft.apex)

    def update(self, eps, sigma0, history: dict, dt, strength=1.0, ops=NUMPY) -> dict:
        """Stress and new history for the total strain ``eps`` at the end of a step.

        eps, sigma0: 3×3 total strain and initial stress (Pa); history: the old
        ``eps_p`` (3×3) and ``gamma_p``; dt: step (s); strength: factor (≤ 1 in a
        weak zone) scaling the cone, α → strength·α.  Returns ``sigma``, the new
        ``history`` and the output ``fields`` (names shared by all models):
        stress, equivalent_plastic_strain γ^p, plastic_strain_rate dγ/dt (1/s),
        plastic_volume_strain e_p, friction α, dilatancy Λ, overstress f (Pa), and
        hardening_modulus h (Pa, :meth:`hardening_modulus`).
        """
        eps_p, gamma_p = history["eps_p"], history["gamma_p"]
        alpha, Lam = self.friction_and_dilatancy(eps_p, gamma_p, ops)
        alpha = strength * alpha
        eps_e = eps - eps_p
        sigma_trial = (sigma0 + ops.scale(2 * self.G, ops.dev(eps_e))
                       + ops.scale(self.K * ops.tr(eps_e), ops.I))
        ret = self._return(sigma_trial, alpha, Lam, gamma_p, self.cfg.viscosity / dt, ops)
        eps_p_new = eps_p + ret.deps_p
        gamma_new = gamma_p + ret.dgamma
        return {
            "sigma": ret.sigma,
            "history": {"eps_p": eps_p_new, "gamma_p": gamma_new},
            "fields": {
                "stress": ret.sigma,
                "equivalent_plastic_strain": gamma_new,
                "plastic_strain_rate": ret.dgamma / dt,
                "plastic_volume_strain": ops.tr(eps_p_new),
                "friction": alpha + 0.0 * gamma_p,
                "dilatancy": Lam + 0.0 * gamma_p,
                "overstress": drucker_prager_yield(ret.sigma, alpha,
                                                   self.adhesion(gamma_new, ops), ops),
                "hardening_modulus": self.hardening_modulus(ret.sigma, eps_p_new, gamma_new,
                                                            strength, ops) + 0.0 * gamma_p,
            },
        }


__all__ = ["NikolaevskiiPerzyna", "NikolaevskiiConfig", "dilatancy_rate", "friction_hardening",
           "mean_stress", "sqrt_J2", "ConfigError"]
