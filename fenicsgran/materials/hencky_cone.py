"""Kelvin–Voigt/Stokes + Hencky-cone model of a granular material at finite strain.

Seed: "The theory of finite strains of a granular material".  Cauchy stress, tension positive,
Pa; pressure p = −tr σ/3 (compression positive) where named.

    σ = σᵛ + σᶜ                                                      (2.1)
    σᵛ = (m − 2η/3) θ(e) δ + 2η e,   e = sym(Ḟ F⁻¹)  (Stokes; m, η in Pa·s)
    σᶜ = ρ ∂Φ/∂h = ρ sᵖ − q δ                                    (2.4), (2.5)

with h = ln √b the Hencky strain of b = F Fᵀ, θ(h) = tr h = ln(ρ0/ρ) (1.6), the Hooke stress
ρ0 s = k θ δ + 2μ dev h (moduli k, μ of the compact medium), sᵖ its energy-norm projection onto
the Mises–Schleicher cone τ ≤ ϰ p (τ = √J2) in closed form (inside, apex, cone surface), the
friction ϰ(ρ) the power law (1.8), zero below ρ*, and q the corrective pressure of the density
dependence (the seed's (2.5) corrected).  h is exact in closed form for the block formulations;
``3d`` uses (2.9) (:mod:`fenicsgran.materials.log_strain`).

Derivation and design notes: docs/models.md.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

from fenicsgran.schema import bounds, require
from . import log_strain
from .base import FiniteStrainMaterial, FlowingLaw
from .ops import NUMPY

FRICTION_LINEAR_BELOW = 1e-3
"""β below which the power law (1.8) is continued linearly (finite slope at ρ*)."""

SERIES_SWITCH = 1e-2
"""Below this x² = (r/l̄)², g(x²) = atanh(x)/x is evaluated by its series (error < 1e-11)."""


@dataclass
class HenckyConeConfig:
    """``[material]`` keys of the Hencky-cone model (SI units)."""

    k: float = bounds(0.0, lo_open=True, default=1.0e8,
                      doc="bulk modulus of the compact medium, Pa")
    mu: float = bounds(0.0, lo_open=True, default=1.0e8,
                       doc="shear modulus of the compact medium, Pa")
    m: float = bounds(0.0, default=0.0, doc="bulk viscosity, Pa·s")
    eta: float = bounds(0.0, lo_open=True, default=1.0e4, doc="shear viscosity, Pa·s")
    kappa0: float = bounds(0.0, math.sqrt(3) / 2, lo_open=True, hi_open=True, default=0.5,
                           doc="friction ϰ0 at the initial density (ϰ < √3/2: no jamming)")
    rho0: float = bounds(0.0, lo_open=True, default=1600.0, doc="initial density, kg/m³")
    rho_star: float = bounds(0.0, lo_open=True, default=1280.0,
                             doc="critical density ρ* < ρ0, where the friction falls to ϰ* "
                                 "(kappa_star; 0 by default), kg/m³")
    n: float = bounds(0.0, 10.0, default=0.5, doc="exponent of the power law (1.8)")
    kappa_star: float = bounds(0.0, math.sqrt(3) / 2, hi_open=True, default=0.0,
                               doc="friction ϰ* of the critical state ρ ≤ ρ*: (1.8) generalized to "
                                   "ϰ* + (ϰ0 − ϰ*) β^n (0: the seed's law, frictionless flow)")

    def flowing_limit_keys(self) -> frozenset:
        """The keys the flowing limit (``HenckyCone.flowing_limit``) and the Eulerian driver
        read: ϰ*, η, ρ* of the law, ρ0 (the filled hopper's density) and ϰ0 (the bound of ϰ*);
        the solid's k, μ, m, n are not."""
        return frozenset({"kappa_star", "eta", "rho_star", "rho0", "kappa0"})

    def validate(self):
        """Require ρ* < ρ0 and ϰ* ≤ ϰ0."""
        require(self.kappa_star <= self.kappa0,
                f"material.kappa_star = {self.kappa_star!r} is outside the allowed range "
                f"[0, kappa0 = {self.kappa0!r}]")
        require(self.rho_star < self.rho0,
                f"material.rho_star = {self.rho_star!r} is outside the allowed range (0, rho0 = "
                f"{self.rho0!r})")


def hencky_strain(F, ops):
    """h = ln √(F Fᵀ): the block form with UFL, the general (2.9) with numpy.

    With UFL this is :func:`hencky_strain_block`, valid for the block
    formulations only (the driver supplies a quadrature-point h for ``3d``,
    see :class:`fenicsgran.simulation.QuadratureLogStrain`); with numpy it is
    :func:`fenicsgran.materials.log_strain.hencky_strain`, exact for any F.
    """
    if ops.name == "numpy":
        return log_strain.hencky_strain(F)
    return hencky_strain_block(F, ops)


def hencky_strain_block(F, ops):
    """h = ln √(F Fᵀ) for F with an in-plane block and a diagonal out-of-plane stretch (3×3)."""
    b = ops.matmul(F, ops.transpose(F))
    b00, b01, b11, b22 = (ops.comp(b, 0, 0), ops.comp(b, 0, 1), ops.comp(b, 1, 1),
                          ops.comp(b, 2, 2))
    lbar = (b00 + b11) / 2
    d00 = (b00 - b11) / 2
    r2 = d00 * d00 + b01 * b01
    x2 = r2 / (lbar * lbar)
    series = 1 + x2 / 3 + x2**2 / 5 + x2**3 / 7 + x2**4 / 9
    x = ops.sqrt(ops.maximum(x2, SERIES_SWITCH))
    exact = ops.ln((1 + x) / (1 - x)) / (2 * x)
    g = ops.where(ops.le(x2, SERIES_SWITCH), series, exact)
    iso = ops.ln(lbar * lbar - r2) / 4
    a = g / (2 * lbar)
    zero = 0.0 * iso
    return ops.matrix([[iso + a * d00, a * b01, zero],
                       [a * b01, iso - a * d00, zero],
                       [zero, zero, ops.ln(b22) / 2]])


class HenckyCone(FiniteStrainMaterial):
    """Kelvin–Voigt/Stokes + Mises–Schleicher cone on Hencky's strain (see module docstring)."""

    name = "hencky_cone"
    config = HenckyConeConfig
    history: dict = {}
    """No history variables: the state is the deformation itself (and F of the last step)."""
    elastic_preconditioner = False
    """On the cone the deviatoric tangent is the Stokes stiffness η/Δt (4e4 Pa in the default
    cylinder, η = 1e4 Pa·s, Δt = 0.25 s), four orders below the compact medium's μ = 1e8 Pa
    that the elastic preconditioner carries: FGMRES with its AMG failed 27 linear solves in
    the first 151 steps of a coarse 3D cylinder of the default material (4,947 dofs), and
    from the second step on with stiff grains (k = μ = 1e9 Pa, η = 1e3 Pa·s), where MUMPS
    fails none (:func:`fenicsgran.simulation.auto_linear_solver`)."""

    def __init__(self, cfg: HenckyConeConfig):
        super().__init__(cfg)

    @property
    def reference_density(self) -> float:
        """ρ0, kg/m³."""
        return self.cfg.rho0

    @property
    def critical_density(self) -> float:
        """ρ* of (1.8), kg/m³."""
        return self.cfg.rho_star

    @property
    def shear_viscosity(self) -> float:
        """η of the Stokes stress (2.1), Pa·s."""
        return self.cfg.eta

    @property
    def bulk_viscosity(self) -> float:
        """m of the Stokes stress (2.1), Pa·s."""
        return self.cfg.m

    @property
    def friction_exponent(self) -> float:
        """n of the power law (1.8)."""
        return self.cfg.n

    @property
    def poisson_ratio(self) -> float:
        """Poisson ratio (3k − 2μ)/(2(3k + μ)) of the compact medium."""
        k, mu = self.cfg.k, self.cfg.mu
        return (3 * k - 2 * mu) / (2 * (3 * k + mu))

    @property
    def wave_modulus(self) -> float:
        """P-wave (constrained) modulus k + 4μ/3 of the compact medium, Pa.

        A stiffness scale (penalties)."""
        return self.cfg.k + 4 * self.cfg.mu / 3

    def cone_at_rest(self):
        """(α, H) of the equivalent cone √J2 + α(σ_m − H): the Mises–Schleicher τ ≤ ϰ0 p is
        α = ϰ0, H = 0."""
        return self.cfg.kappa0, 0.0

    def simple_shear_limit_ratio(self) -> float:
        """τ/σ at the limit state of simple shear at rest: 1/ν0, ν0 = √(1/ϰ0² − 4/3)
        (seed (3.4), §5)."""
        return 1.0 / math.sqrt(1.0 / self.cfg.kappa0**2 - 4.0 / 3.0)

    def max_stable_dt(self) -> float:
        """No step bound: the Stokes viscosity keeps every implicit step well posed."""
        return math.inf

    @property
    def newtonian_critical_state(self) -> bool:
        """The seed's (1.8), ϰ* = 0: a Newtonian fluid of viscosity η at ρ*."""
        return self.cfg.kappa_star == 0.0

    def flowing_limit(self) -> FlowingLaw:
        """The critical state ρ = ρ*, ϰ = ϰ* = ``kappa_star``: the cone stress on the cone τ = ϰ* p,
        coaxial with the strain rate, plus the Stokes stress 2η e of the isochoric flow (2.1).

        At ρ* the density is stationary and the flow isochoric (θ(e) = 0, so m drops out); the
        corrective pressure q of (2.5) is isotropic and is taken into the pressure, the
        Lagrange multiplier of the isochoric flow.  With the seed's (1.8) (ϰ* = 0) the flowing
        material is a Newtonian fluid of viscosity η (the flow zone of (4.3)).
        """
        c = self.cfg
        return FlowingLaw(friction=c.kappa_star, adhesion=0.0, viscosity=c.eta,
                          density=c.rho_star,
                          origin="hencky_cone: (2.1), (2.4)–(2.5) at ρ = ρ*, ϰ = ϰ* "
                                 "(generalized (1.8))")

    # --- density-dependent friction (1.8) --------------------------------
    def friction(self, rho, ops=NUMPY):
        """ϰ(ρ) = ϰ0 β^n, β = (1 − ρ*/ρ)/(1 − ρ*/ρ0) for ρ ≥ ρ*, 0 below   (1.8).

        For n < 1 the power law has an infinite slope at ρ*, which stalls
        Newton as the flowing layer approaches the critical density; below
        β = FRICTION_LINEAR_BELOW the law is continued linearly through zero
        (ϰ = ϰ0 β_l^n β/β_l, continuous with a finite slope; ϰ < 0.03 ϰ0 there
        for n = 1/2), which changes ϰ only where it is already nearly zero.
        With ``kappa_star`` ϰ* > 0 the law is ϰ* + (ϰ0 − ϰ*) × the same function of β:
        the critical state keeps the friction ϰ* (ϰ* = 0 is the seed's (1.8)).
        """
        c = self.cfg
        beta = ops.maximum((1 - c.rho_star / rho) / (1 - c.rho_star / c.rho0), 0.0)
        bl = FRICTION_LINEAR_BELOW
        shape = ops.where(ops.le(beta, bl), bl ** c.n * beta / bl, ops.maximum(beta, bl) ** c.n)
        if c.kappa_star == 0.0:
            return c.kappa0 * shape
        return c.kappa_star + (c.kappa0 - c.kappa_star) * shape

    def friction_slope(self, rho, ops=NUMPY):
        """ρ dϰ/dρ (dimensionless) of :meth:`friction`."""
        c = self.cfg
        beta = ops.maximum((1 - c.rho_star / rho) / (1 - c.rho_star / c.rho0), 0.0)
        bl = FRICTION_LINEAR_BELOW
        scale = c.kappa0 - c.kappa_star if c.kappa_star else c.kappa0
        dk_dbeta = scale * ops.where(ops.le(beta, bl), bl ** (c.n - 1) + 0.0 * beta,
                                     c.n * ops.maximum(beta, bl) ** (c.n - 1))
        dbeta = (c.rho_star / rho) / (1 - c.rho_star / c.rho0)   # ρ dβ/dρ
        return ops.where(ops.gt(beta, 0.0), dk_dbeta * dbeta, 0.0 * beta)

    def free_energy(self, F, ops=NUMPY, hencky=None):
        """Φ(h) = |Sᵖ|²_E/(2ρ0) per unit mass (J/kg): |S|²_E = p²/k + τ²/μ, S = ρ0 s (after (2.4)).

        Piecewise: 0 in the apex regime, (kθ² + μγ²)/(2ρ0) inside K and
        μk(ϰγ − θ)²/(2ρ0(μ + ϰ²k)) on the cone surface, with ϰ = ϰ(ρ(h)).
        """
        c = self.cfg
        h = hencky(F) if hencky is not None else hencky_strain(F, ops)
        theta = ops.tr(h)
        hd = ops.dev(h)
        gamma = ops.sqrt(2 * ops.inner(hd, hd) + 1e-30)
        kappa = self.friction(c.rho0 / ops.det(F), ops)
        inside = ops.le(c.mu * gamma + kappa * c.k * theta, 0.0)
        apex = ops.le(kappa * gamma - theta, 0.0)
        surface = c.mu * c.k * (kappa * gamma - theta) ** 2 / (c.mu + kappa**2 * c.k)
        elastic = c.k * theta**2 + c.mu * gamma**2
        return ops.where(inside, elastic, ops.where(apex, 0.0 * theta, surface)) / (2 * c.rho0)

    # --- the stress ------------------------------------------------------
    def update(self, F, F_prev, history, dt, strength=1.0, ops=NUMPY, hencky=None) -> dict:
        """Cauchy stress at the end of a step from F (3×3) and F of the last step (dt in s).

        ``hencky``: optional h(F) to use instead of :func:`hencky_strain` (the
        driver's quadrature-point Hencky strain of a general 3D F).

        ``strength`` scales the friction ϰ (weak zones).  Returns ``sigma`` and
        the output ``fields``: stress, density ρ, friction ϰ, volume_strain
        θ(h), shear_strain γ(h), shear_rate γ(e) (1/s), corrective_pressure q; and,
        under the names the band measurement reads, plastic_strain_rate = γ(e)
        and dilatancy = ϰ (associated cone).
        """
        c = self.cfg
        I = ops.I
        h = hencky(F) if hencky is not None else hencky_strain(F, ops)
        theta = ops.tr(h)
        hd = ops.dev(h)
        gamma = ops.sqrt(2 * ops.inner(hd, hd) + 1e-30)
        J = ops.det(F)
        rho = c.rho0 / J
        kappa = strength * self.friction(rho, ops)
        # Hooke stress S = ρ0 s and its energy-norm projection onto K
        p_s = -c.k * theta
        tau_s = c.mu * gamma
        inside = ops.le(tau_s, kappa * p_s)
        apex = ops.le(c.mu * p_s + kappa * c.k * tau_s, 0.0)
        p_pi = (c.mu * p_s + kappa * c.k * tau_s) / (c.mu + kappa**2 * c.k)
        S = ops.scale(c.k * theta, I) + ops.scale(2 * c.mu, hd)
        S_surface = ops.scale(-p_pi, I) + ops.scale(p_pi * kappa / tau_s, ops.scale(2 * c.mu, hd))
        S_pi = ops.where(inside, S, ops.where(apex, 0.0 * S, S_surface))
        # corrective pressure of the density dependence of ϰ (nonzero on the surface only)
        plus = lambda z: ops.maximum(z, 0.0)  # noqa: E731
        q = ((rho / c.rho0) * self.friction_slope(rho, ops) * strength * c.mu * c.k
             * plus(c.mu * gamma + kappa * c.k * theta) * plus(kappa * gamma - theta)
             / (c.mu + kappa**2 * c.k) ** 2)
        sigma_c = ops.scale(rho / c.rho0, S_pi) - ops.scale(q, I)
        # Stokes viscous stress of the strain rate e = sym(Ḟ F⁻¹), Ḟ F⁻¹ taken at the step's
        # midpoint F_½ = (F + F_prev)/2: (Q − I)(Q + I)⁻¹ is skew for a rotation Q, so a rigid
        # rotation of the step gives e = 0 at any angle (with F⁻¹ instead of F_½⁻¹ it gave
        # (1 − cos Δθ)/Δt), and a simple shear's e stays exact
        L = ops.matmul((F - F_prev) / dt, ops.inv((F + F_prev) / 2))
        e = (L + ops.transpose(L)) / 2
        theta_e = ops.tr(e)
        sigma_v = ops.scale((c.m - 2 * c.eta / 3) * theta_e, I) + ops.scale(2 * c.eta, e)
        sigma = sigma_v + sigma_c
        ed = ops.dev(e)
        return {
            "sigma": sigma,
            "history": {},
            "fields": {
                "stress": sigma,
                "density": rho,
                "friction": kappa,
                "volume_strain": theta,
                "shear_strain": gamma,
                "shear_rate": ops.sqrt(2 * ops.inner(ed, ed) + 1e-30),
                # the names the band measurement reads: the flow indicator and the cone's
                # dilatancy (the cones C and K are conjugate: associated, β = μ = ϰ)
                "plastic_strain_rate": ops.sqrt(2 * ops.inner(ed, ed) + 1e-30),
                "dilatancy": kappa,
                "corrective_pressure": q,
            },
        }
