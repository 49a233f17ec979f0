"""The constitutive-model contract: what drivers and problems may ask of a material.

A model is a small object built from its ``[material]`` dataclass: it declares
its name, its config class and its quadrature-point history, and it has one
job — the stress (and the new history) at the end of a step, written once
against :mod:`fenicsgran.materials.ops` so that the same code builds the UFL
residual (whose ``ufl.derivative`` is the consistent tangent) and runs in the
numpy material-point driver.  It knows no mesh, no solver and no problem.

Two kinds, told apart by their base class (the solid driver checks it):

* :class:`SmallStrainMaterial` — ``update(eps, sigma0, history, dt, strength, ops)``
  from the total small strain ε and an initial stress σ0 (Pa);
* :class:`FiniteStrainMaterial` — ``update(F, F_prev, history, dt, strength, ops,
  hencky=None)`` from the deformation gradient at the end and at the start of
  the step (Cauchy stress; the driver takes P = J σ F⁻ᵀ).

Problems read a model only through the properties declared here (moduli,
densities, viscosities, the cone at rest): "a problem never knows which model
it runs".  A property a model does not have is ``None``.  The Eulerian flow
driver reads :meth:`Material.flowing_limit`, the model's critical-state law.
Tension positive; SI units.
"""

from __future__ import annotations

import abc
import math
import typing
from dataclasses import dataclass


@dataclass(frozen=True)
class FlowingLaw:
    """A model's flowing (critical-state) limit: an isochoric pressure-dependent viscoplastic law.

    Where the material flows (strain rate D ≠ 0, deviatoric since tr D = 0),

        s = 2 η_eff D,   η_eff = friction · (p + adhesion)/γ̇ + viscosity,   γ̇ = √(2 D:D),

    i.e. √J2 = friction · (p + adhesion) + viscosity · γ̇ (p = −tr σ/3 > 0 in
    compression, Pa); where the stress lies inside the cone the material is
    rigid.  ``density`` (kg/m³) is the density of the flowing material.
    ``origin`` names the seed equations the limit is derived from.
    """

    friction: float  # μ: √J2 = μ p on the flowing cone (dimensionless)
    adhesion: float  # H, Pa: the cone's apex at p = −H
    viscosity: float  # η, Pa·s: the viscous (rate) part of the flowing stress
    density: float  # ρ, kg/m³, of the flowing (critical-state) material
    origin: str  # e.g. "nikolaevskii (1.1), (4.3)–(4.4) at χ = 1; Perzyna overstress"


class Material(abc.ABC):
    """Base of every constitutive model (see the module docstring)."""

    name: typing.ClassVar[str]
    """Registry name (``fenicsgran run ... --model NAME``)."""
    config: typing.ClassVar[type]
    """The ``[material]`` dataclass."""
    history: typing.ClassVar[dict]
    """Name -> shape of each quadrature-point history variable (empty: none)."""
    elastic_preconditioner: typing.ClassVar[bool] = True
    """Whether the small-strain elastic stiffness (:func:`fenicsgran.forms.elastic_stiffness`,
    from ``wave_modulus`` and ``poisson_ratio``) preconditions the model's consistent tangent
    through its plastic flow: ``solver.linear_solver = "auto"`` chooses ``elastic_amg`` above
    its direct limit only then, else MUMPS at every size."""

    def __init__(self, cfg):
        self.cfg = cfg

    # --- what problems may read ------------------------------------------
    @property
    @abc.abstractmethod
    def poisson_ratio(self) -> float:
        """Elastic Poisson ratio ν (the Rudnicki–Rice prediction uses it)."""

    @property
    @abc.abstractmethod
    def wave_modulus(self) -> float:
        """P-wave (constrained) modulus, Pa: the stiffness scale of penalties."""

    @abc.abstractmethod
    def cone_at_rest(self) -> tuple:
        """(α, H) of the initial cone √J2 + α(σ_m − H) = 0 (H in Pa)."""

    @abc.abstractmethod
    def simple_shear_limit_ratio(self) -> float:
        """τ/σ at the limit state of constrained simple shear of the material at rest."""

    def max_stable_dt(self) -> float:
        """Largest step (s) keeping the regularized step well posed; ∞ when there is no bound."""
        return math.inf

    stable_step_rule: str = ""
    """The bound of :meth:`max_stable_dt` in words, with the keys that move it (for messages)."""

    @property
    def shear_modulus(self) -> float | None:
        """Elastic shear modulus G, Pa, the unit of Rudnicki–Rice's h_crit/G (None: no constant
        one)."""
        return None

    @property
    def reference_density(self) -> float | None:
        """Density of the material at rest ρ0, kg/m³ (None: the model has no density)."""
        return None

    @property
    def critical_density(self) -> float | None:
        """Critical (flowing) density ρ*, kg/m³, or None."""
        return None

    @property
    def shear_viscosity(self) -> float | None:
        """Stokes shear viscosity η of the viscous stress, Pa·s, or None."""
        return None

    @property
    def bulk_viscosity(self) -> float | None:
        """Stokes bulk viscosity m, Pa·s, or None."""
        return None

    @property
    def friction_exponent(self) -> float | None:
        """Exponent n of a density-dependent friction law ϰ(ρ), or None."""
        return None

    def closed_form_note(self) -> str | None:
        """Why the seed's flow-zone closed forms do not apply, or None when they do."""
        if self.newtonian_critical_state:
            return None
        return (f"the seed's flow-zone closed forms assume a Newtonian fluid at the critical "
                f"density (friction 0 there); the model {self.name!r} flows with friction "
                f"{self.flowing_limit().friction:g} at its critical state, so no prediction is "
                f"given")

    @property
    def newtonian_critical_state(self) -> bool:
        """True when the material flows at its critical density as a Newtonian fluid (no
        friction there): the flow-zone closed forms of the Hencky-cone seed, (4.3)–(4.4),
        (5.9) and (6.2), assume it."""
        return False

    def flowing_limit(self) -> FlowingLaw:
        """The critical-state flowing law the Eulerian driver uses (see :class:`FlowingLaw`)."""
        raise NotImplementedError(f"the model {self.name!r} declares no flowing limit")


class SmallStrainMaterial(Material):
    """A model of the total small strain ε = sym ∇u on top of an initial stress σ0."""

    @abc.abstractmethod
    def update(self, eps, sigma0, history: dict, dt, strength=1.0, ops=None) -> dict:
        """Stress at the end of a step: ``sigma``, the new ``history`` and output ``fields``.

        eps, sigma0: 3×3 (Pa for σ0); history: the committed history
        variables; dt: the step, s; strength: factor (≤ 1 in a weak zone) on
        the cone; ops: the tensor backend (UFL or numpy).
        """


class FiniteStrainMaterial(Material):
    """A model of the deformation gradient F (Cauchy stress; total Lagrangian forms use J σ F⁻ᵀ)."""

    @abc.abstractmethod
    def update(self, F, F_prev, history: dict, dt, strength=1.0, ops=None, hencky=None) -> dict:
        """Cauchy stress at the end of a step from F and F of the last step (3×3).

        ``hencky``: an optional h(F) the driver supplies (the quadrature-point
        Hencky strain of a general 3D F).  Returns ``sigma``, ``history`` and
        ``fields`` as :meth:`SmallStrainMaterial.update`.
        """
