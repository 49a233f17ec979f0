"""Cone yield surfaces shared by the constitutive models (tension positive).

Nikolaevskii's yield condition (seed nikolaevskii-1975, eq. 1.1)
``(2/√3) τ − α p − α H = 0`` is, with ``(2/√3) τ = √J2`` and ``p = −σ_m``,
the Drucker–Prager cone

    f(σ) = √J2 + α (σ_m − H),                  σ_m = tr σ / 3,

with friction coefficient α and adhesion H (Pa; the apex sits at σ_m = H).
The non-associated flow rule (1.3) is ``dε^p = dγ (s / (2√J2) + Λ/3 I)``:
``dγ`` is the equivalent plastic shear strain increment of Rudnicki–Rice
(``dγ = √(2 de^p:de^p)``, ``de^p`` its deviator) and ``tr dε^p = Λ dγ``
(Λ > 0 dilation).
"""
from __future__ import annotations

from dataclasses import dataclass

from .ops import NUMPY

J2_FLOOR = 1e-30
"""Added to J2 under square roots (Pa²) so the unused branch of a conditional stays finite."""


def mean_stress(sigma, ops=NUMPY):
    """σ_m = tr σ / 3 (Pa, tension positive)."""
    return ops.tr(sigma) / 3


def sqrt_J2(sigma, ops=NUMPY):
    """√J2 = √(s:s/2) (Pa), s the stress deviator; equals Nikolaevskii's (2/√3)τ."""
    s = ops.dev(sigma)
    return ops.sqrt(ops.inner(s, s) / 2 + J2_FLOOR)


def drucker_prager_yield(sigma, alpha, H, ops=NUMPY):
    """f = √J2 + α (σ_m − H)  (seed nikolaevskii (1.1)); f < 0 elastic (Pa)."""
    return sqrt_J2(sigma, ops) + alpha * (mean_stress(sigma, ops) - H)


@dataclass(frozen=True)
class ConeReturn:
    """Result of the closed-form Perzyna return onto the Drucker–Prager cone."""

    sigma: object        # updated stress (Pa)
    deps_p: object       # plastic strain increment (3×3)
    dgamma: object       # equivalent plastic shear strain increment (≥ 0)
    f_trial: object      # trial overstress f(σ_trial) (Pa)
    apex: object         # True where the return went to the apex


def perzyna_cone_return(sigma_trial, alpha, Lam, H, K, G, viscous_modulus, softening=0.0,
                        ops=NUMPY) -> ConeReturn:
    """Backward-Euler Perzyna update on the Drucker–Prager cone, in closed form.

    The overstress law ``dγ/dt = ⟨f⟩/η`` integrated with backward Euler reads
    ``f(σ_{n+1}, H_{n+1}) = (η/Δt) dγ``; ``viscous_modulus`` is η/Δt (Pa), η = 0
    giving the rate-independent return.  With α and Λ fixed over the step and
    the adhesion softening linearly, ``H_{n+1} = H − softening·dγ``, both regimes
    are linear in dγ:

    * cone surface: s shrinks radially,
      ``dγ = f_trial / (G + α K Λ − α·softening + η/Δt)``;
    * apex (when the cone return would invert the deviator,
      ``√J2_trial ≤ G dγ``): s → 0 and the volumetric flow ``Λ dγ`` brings σ_m
      to the (viscous) apex, ``dγ = α(σ_m,trial − H)/(α K Λ − α·softening + η/Δt)``.
      There dγ is the multiplier of the volumetric flow; the deviatoric plastic
      strain √J2_trial/G is at most dγ, so γ^p (the accumulated dγ) also counts
      the volumetric flow at the apex.

    The two coincide on the regime boundary, so σ is continuous.  The apex
    regime needs ``αKΛ − α·softening + η/Δt > 0``: a non-dilatant (Λ = 0),
    rate-independent cone cannot relieve a hydrostatic tension; the viscosity
    is what makes that state well posed.
    """
    sm = mean_stress(sigma_trial, ops)
    s = ops.dev(sigma_trial)
    q = ops.sqrt(ops.inner(s, s) / 2 + J2_FLOOR)
    f_tr = q + alpha * (sm - H)
    d_vol = alpha * K * Lam - alpha * softening + viscous_modulus
    dgamma_cone = f_tr / (G + d_vol)
    apex = ops.le(q - G * dgamma_cone, 0.0)
    dgamma_apex = alpha * (sm - H) / d_vol
    plastic = ops.gt(f_tr, 0.0)
    dgamma = ops.where(plastic, ops.where(apex, dgamma_apex, dgamma_cone), 0.0 * f_tr)
    # deviatoric plastic strain: radial return on the cone, all of s at the apex
    dev_factor = ops.where(plastic, ops.where(apex, 1.0 / (2 * G), dgamma / (2 * q)), 0.0 * q)
    deps_p = ops.scale(dev_factor, s) + ops.scale(Lam * dgamma / 3, ops.I)
    sigma = sigma_trial - ops.scale(2 * G, ops.dev(deps_p)) - ops.scale(K * ops.tr(deps_p), ops.I)
    return ConeReturn(sigma=sigma, deps_p=deps_p, dgamma=dgamma, f_trial=f_tr, apex=apex)
