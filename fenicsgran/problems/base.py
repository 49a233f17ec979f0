"""The problem contract: what a driver asks of a boundary-value problem.

A problem is geometry + conditions + loading + observables.  It is built from
``(cfg, comm, material)`` — the resolved run configuration, the MPI
communicator and the constitutive model, of which it reads only the
properties declared in :class:`fenicsgran.materials.base.Material` — and it
builds its mesh in the constructor (collective).

:class:`Problem` holds the hooks every driver calls; :class:`SolidProblem`
adds those of the Lagrangian displacement driver
(:class:`fenicsgran.simulation.Simulation`), :class:`FlowProblem` those of the
Eulerian velocity–pressure driver (:class:`fenicsgran.flow.SteadyFlow`).  Every optional hook has a
documented no-op default here, so the driver calls them all unconditionally.
All hooks that reduce over ranks are collective: every rank calls them.
"""

from __future__ import annotations

import numpy as np
import ufl


class Problem:
    """Hooks common to every driver (``sim`` below is the driver running the problem).

    Required: ``observe``, ``progress``, ``results``.  Optional (defaults
    below): ``start``, ``finished``, ``plots``.
    """

    def __init__(self, cfg, comm, material):
        self.cfg, self.comm, self.material = cfg, comm, material

    def start(self, sim) -> None:
        """Before the first step, once the driver's forms exist: compile observables."""

    def observe(self, sim) -> dict:
        """One ``history.csv`` row of observables after an accepted step (collective)."""
        raise NotImplementedError

    def progress(self, row: dict) -> str:
        """A short progress text for the log line of a step, from its history row."""
        return ""

    def finished(self, sim) -> str | None:
        """A reason to stop the run after the step just accepted (None: go on)."""
        return None

    def results(self, sim) -> dict:
        """The summary's ``results`` (collective); keys documented in the problem's docstring."""
        raise NotImplementedError

    def plots(self, writer, results: dict) -> None:
        """PNG figures of the run (collective: ranks may gather; rank 0 draws)."""


class SolidProblem(Problem):
    """A problem of the Lagrangian displacement driver.

    Required attributes: ``mesh``, ``formulation`` (a key of
    :data:`fenicsgran.kinematics.GRADIENTS`), ``degree``,
    ``quadrature_degree``.  Required hooks: ``dirichlet``, ``external_work``,
    ``time_span``, ``set_load`` (and those of :class:`Problem`).
    """

    displacement_dim: int | None = None
    """Components of the displacement (None: the mesh's geometric dimension)."""

    def dirichlet(self, V) -> list:
        """Dirichlet conditions on the displacement space V (``fem.dirichletbc`` list)."""
        raise NotImplementedError

    def external_work(self, v):
        """UFL virtual work of the loads (body forces, tractions) on the test function v (N·m)."""
        raise NotImplementedError

    def time_span(self) -> tuple:
        """(end time, nominal step), s."""
        raise NotImplementedError

    def set_load(self, t: float) -> None:
        """Set the time-dependent loads and boundary values to their values at t (s)."""
        raise NotImplementedError

    def initial_stress(self):
        """Initial stress σ0 of small-strain models (3×3 UFL, Pa, tension positive): zero."""
        return 0.0 * ufl.Identity(3)

    def strength_factor(self):
        """Factor on the cone's friction (≤ 1 in a weak zone): a Function, a Constant or 1.0."""
        return 1.0

    def extra_residual(self, sim, v):
        """UFL residual terms that depend on the displacement beyond the stress (inertia,
        contact, friction), added to the driver's residual; None: none."""
        return None

    def output_fields(self, sim) -> dict:
        """Name -> UFL expression of extra quadrature-point output fields, evaluated after each
        accepted step; the model's own fields of the same name take precedence."""
        return {}

    def breakpoints(self) -> list:
        """Times (s) every step must land on (stage boundaries)."""
        return []

    def stage_dt(self, t: float) -> float | None:
        """Nominal step (s) of the stage that starts at t; None: keep the run's nominal step."""
        return None


class FlowProblem(Problem):
    """A problem of the Eulerian velocity–pressure driver (:class:`fenicsgran.flow.SteadyFlow`).

    Required attributes: ``mesh`` (2D), ``formulation`` (``"plane_strain"`` or
    ``"axisymmetric"``), ``quadrature_degree``, ``steady_monitor`` (the key of an
    ``observe`` row whose relative change over the last halving of the regularization
    decides ``steady``).  Required hooks: ``velocity_dirichlet``, ``gravity_vector``,
    ``strain_rate_scale``, ``volume_rate``, ``cross_section_area`` (and those of :class:`Problem`;
    ``observe`` is called after every continuation step).  Its ``[loading]`` carries the
    driver's keys (``regularization``, ``pressure_smoothing``, ``nonlocal_length``, the
    continuation's; :class:`fenicsgran.problems.hopper_flow.HopperFlowLoading`).
    """

    steady_monitor: str = ""

    def velocity_dirichlet(self, W) -> list:
        """Dirichlet conditions on the velocity block of the mixed space W."""
        raise NotImplementedError

    def gravity_vector(self):
        """The body force per unit mass g (UFL vector, m/s²)."""
        raise NotImplementedError

    def strain_rate_scale(self) -> float:
        """A strain rate of the flow (1/s): where the regularization δ starts."""
        raise NotImplementedError

    def volume_rate(self) -> float:
        """The volume discharge Q_v (m²/s per metre, or m³/s; collective)."""
        raise NotImplementedError

    def cross_section_area(self, y):
        """Area A(y) of the flow's cross-section at height y (m per metre, or m²; y a UFL
        expression or a numpy array): with Q_v, the mean speed Q_v/A(y) there, the scale of the
        stagnant-zone rule."""
        raise NotImplementedError

    def bulk_density(self) -> float:
        """Density (kg/m³) for a flowing law without one."""
        raise NotImplementedError

    def boundary_residual(self, flow, v, p, wv, q):
        """UFL boundary terms (weak wall conditions, friction, surface loads); None: none."""
        return None

    def local_pressure_facets(self):
        """Local facet indices (numpy int32 array) where the non-local pressure of
        ``loading.nonlocal_length`` equals the pressure, p̃ = p (the free surfaces; ∂p̃/∂n = 0 on
        the other boundaries); none by default."""
        return np.zeros(0, dtype=np.int32)

    def output_fields(self, flow) -> dict:
        """Name -> UFL expression of extra quadrature-point output fields."""
        return {}
