"""The solid driver: a Lagrangian displacement run of a problem and its material.

Data flow is one way: the problem (:class:`~fenicsgran.problems.base.SolidProblem`)
supplies the mesh, spaces, boundary conditions, loads and observables; the
material (:class:`~fenicsgran.materials.base.Material`) supplies the stress
and the history update, written once against :mod:`fenicsgran.materials.ops`;
this driver builds the residual with an explicit quadrature degree, lets
``ufl.derivative`` form the consistent tangent, steps in pseudo-time with the
adaptive controller and commits the quadrature-point state only when a step
converges (:meth:`Simulation.step`).

Observables must read the committed ``stress`` field (``qp.functions``): the
UFL stress expression of a rate-dependent model is evaluated with
u_prev = u once a step is accepted, i.e. without its viscous part.

Named timers (:mod:`fenicsgran.timers`): ``fenicsgran: solve`` (the SNES
solve of a step, assembly included), ``fenicsgran: commit`` (history and
output fields), ``fenicsgran: observe`` (the problem's observables), and in
the solver ``fenicsgran: residual assembly`` and ``fenicsgran: Jacobian
assembly``.
"""

from __future__ import annotations

import logging
import math
import time
from dataclasses import dataclass

import numpy as np
import ufl
from dolfinx import fem
from petsc4py import PETSc

from fenicsgran import compat, forms, interrupt, timers
from fenicsgran.driver import Driver, RunStats
from fenicsgran.kinematics import BLOCK_FORMULATIONS, GRADIENTS, VOLUME_WEIGHTS
from fenicsgran.materials.base import FiniteStrainMaterial
from fenicsgran.materials.ops import ufl_ops
from fenicsgran.config import min_stiffness_degree
from fenicsgran.quadrature import QuadratureData, QuadratureLogStrain
from fenicsgran.schema import MAX_STEPS, ConfigError, field_bounds
from fenicsgran.solver import NonlinearSolver, SolveResult, StepController

log = logging.getLogger(__name__)


def check_time_span(t_end: float, dt0: float) -> None:
    """Refuse an end time or a nominal step that is not finite, not positive or not resolvable."""
    if not (math.isfinite(t_end) and math.isfinite(dt0) and t_end > 0.0 and dt0 > 0.0):
        raise ConfigError(
            f"the run's time span is not usable: end time {t_end!r} s, nominal step {dt0!r} s "
            "(check the loading rates and durations)"
        )
    if t_end / dt0 > MAX_STEPS or t_end + dt0 == t_end:
        raise ConfigError(
            f"the nominal step {dt0:.3g} s is below the resolution of the end time {t_end:.3g} s "
            f"(more than {MAX_STEPS:.0e} steps): check the loading rates and the steps"
        )


MANY_STEPS = 1_000_000
"""Least step count (set by the material's stable step) above which a run warns at its start."""


def check_stable_step(t_end: float, dt_nominal: float, dt_max: float, material) -> int:
    """The least number of steps the largest allowed step ``dt_max`` (s) leaves for a run to
    ``t_end`` (s); ConfigError above :data:`MAX_STEPS`, a warning above :data:`MANY_STEPS`.

    ``dt_max`` is the smaller of ``solver.max_dt_fraction`` × the nominal step and the
    material's :meth:`~fenicsgran.materials.base.Material.max_stable_dt`; only the latter can
    make a run of a sensible nominal step endless (a Perzyna viscosity far below the
    softening's scale: 3e11 steps of 1e-10 s for a 30 s biaxial test), and then the message
    names the material's rule.  Called once the mesh is built, before the first step.
    """
    n_min = t_end / dt_max
    rule = material.stable_step_rule
    why = (f"the material's stable step is {dt_max:.3g} s ({rule})"
           if dt_max < dt_nominal and rule else f"the largest step is {dt_max:.3g} s")
    if n_min > MAX_STEPS:
        raise ConfigError(f"{why}, so the run to t = {t_end:.3g} s needs at least {n_min:.3g} "
                          f"steps (more than {MAX_STEPS:.0e})")
    if n_min > MANY_STEPS:
        log.warning("%s: the run to t = %.3g s needs at least %.3g steps", why, t_end, n_min)
    return math.ceil(n_min)


def auto_linear_solver(scfg, n_dofs: int, gdim: int, material=None) -> str:
    """The linear solver of ``solver.linear_solver`` (``auto`` resolved by size, dimension and
    model).

    ``auto``: MUMPS up to ``auto_direct_max_dofs`` global dofs on a 1D/2D mesh and up to
    ``auto_direct_max_dofs_3d`` on a 3D one, above that ``elastic_amg`` (FGMRES + the AMG of
    the elastic stiffness, set up once).  Measured (bench/README.md): in 2D MUMPS is the faster
    per Newton iteration up to 1.01M dofs on 1 and 2 ranks (16.8 against 19.9 s and 9.1 against
    10.3 s there); elastic_amg is 4× faster than GAMG of the Jacobian.  In 3D (the cylinder,
    2 ranks) MUMPS costs 1.95×, 3.3× and 6.7× elastic_amg's time per Newton iteration at 22k,
    54k and 142k dofs; elastic_amg needs about twice the Newton iterations in softening (MUMPS
    is then the faster at 22k, elastic_amg from about 30k) and went through the peak and the
    softening without a step cut at 51k (1 rank) and 126k dofs (2 ranks).

    A ``material`` whose tangent the elastic stiffness does not precondition
    (:attr:`~fenicsgran.materials.base.Material.elastic_preconditioner` false: the Hencky cone)
    gets MUMPS at every size (``Simulation`` warns when ``elastic_amg`` is asked for it): in a 3D
    cylinder of stiff grains (k = μ = 1e9 Pa, η = 1e3 Pa·s, 4,947 dofs, 10 steps) elastic_amg
    failed a linear solve from the second step on (181 failed attempts in 291 steps before it
    was stopped), GAMG of the Jacobian 7 in 17 steps (32 s), MUMPS none (7 s).
    """
    choice = scfg.linear_solver
    poor = material is not None and not material.elastic_preconditioner
    if choice != "auto":
        return choice
    limit = scfg.auto_direct_max_dofs_3d if gdim == 3 else scfg.auto_direct_max_dofs
    return "mumps" if n_dofs <= limit or poor else "elastic_amg"


@dataclass
class StepOutcome:
    """One attempted step: ``accepted`` (converged, committed, t advanced) and the solve."""

    accepted: bool
    dt: float
    solve: SolveResult


class Simulation(Driver):
    """One Lagrangian run of ``problem`` (a :class:`~fenicsgran.problems.base.SolidProblem`)."""

    def __init__(self, cfg, problem, comm):
        self.cfg, self.problem, self.comm = cfg, problem, comm
        self.material = problem.material
        mesh = problem.mesh
        self.mesh = mesh
        qdeg = problem.quadrature_degree
        self.V = compat.vector_space(mesh, problem.degree, dim=problem.displacement_dim)
        self.u = fem.Function(self.V, name="displacement")
        self.u_prev = fem.Function(self.V)  # last converged displacement
        self.u_prev2 = fem.Function(self.V)  # the one before (predictor)
        self._velocity = fem.Function(self.V, name="velocity")
        v, du = ufl.TestFunction(self.V), ufl.TrialFunction(self.V)
        self.dx = ufl.Measure(
            "dx", domain=mesh, metadata={"quadrature_degree": qdeg, "quadrature_scheme": "default"}
        )
        self.qp = QuadratureData(mesh, qdeg, min_degree=min_stiffness_degree(problem.degree),
                                 max_degree=field_bounds(cfg.mesh, "quadrature_degree")[1])
        history = {name: self.qp.add(name, shape) for name, shape in self.material.history.items()}
        self.dt = fem.Constant(mesh, PETSc.ScalarType(1.0))
        self.grad = GRADIENTS[problem.formulation]
        self.finite_strain = isinstance(self.material, FiniteStrainMaterial)
        self.Fdef = ufl.Identity(3) + self.grad(self.u)
        ops = ufl_ops()
        self.log_strain = None
        if self.finite_strain:
            # total Lagrangian: Cauchy stress from F (and the rate from F_n)
            extra = {}
            if problem.formulation not in BLOCK_FORMULATIONS:
                self.log_strain = QuadratureLogStrain(self.qp, self.Fdef, self.u)
                self.log_strain.update()
                extra["hencky"] = self.log_strain.expression
            out = self.material.update(
                self.Fdef,
                ufl.Identity(3) + self.grad(self.u_prev),
                history,
                self.dt,
                strength=problem.strength_factor(),
                ops=ops,
                **extra,
            )
        else:
            out = self.material.update(
                ufl.sym(self.grad(self.u)),
                problem.initial_stress(),
                history,
                self.dt,
                strength=problem.strength_factor(),
                ops=ops,
            )
        # virtual work per reference volume: the stress against the variation of the displacement
        # gradient (= grad(v) for formulations linear in u)
        self.volume_weight = VOLUME_WEIGHTS[problem.formulation](mesh, self.u)
        F = forms.internal_virtual_work(self, out["sigma"], v) - problem.external_work(v)
        extra_terms = problem.extra_residual(self, v)  # terms that depend on u (inertia, contact)
        if extra_terms is not None:
            F = F + extra_terms
        J = ufl.derivative(F, self.u, du)
        self.bcs = problem.dirichlet(self.V)
        self.n_dofs = self.V.dofmap.index_map.size_global * self.V.dofmap.index_map_bs
        choice = auto_linear_solver(cfg.solver, self.n_dofs, mesh.geometry.dim, self.material)
        if choice == "elastic_amg" and not self.material.elastic_preconditioner and comm.rank == 0:
            log.warning("solver.linear_solver = 'elastic_amg': the elastic stiffness preconditions "
                        "the %s model's tangent poorly (its linear solves may fail and cut the "
                        "steps); 'mumps' is the robust choice", self.material.name)
        self.linear_solver = choice
        self.solver = NonlinearSolver(
            F, J, self.u, self.bcs, cfg.solver, comm, linear_solver=choice,
            P_form=forms.elastic_stiffness(self, du, v) if choice == "elastic_amg" else None,
            amg=cfg.solver.elastic_amg,
        )
        if self.log_strain is not None:
            self.solver.before_assembly.append(self.log_strain.update)
        # committed state: new history and output fields, evaluated after convergence
        fields = dict(out["fields"])
        fields.update({k: e for k, e in problem.output_fields(self).items() if k not in fields})
        self.qp.add_fields(fields)
        self._commit_exprs = self.qp.compile_together({**out["history"], **fields})
        self.field_names = list(fields)
        self.t = 0.0
        self.step_count = 0
        self.total_newton = 0
        self.dt_prev = None
        self.stop_reason = None
        self.last_residuals = []
        self.residual_log = []  # SNES residual norms of every accepted step
        self.interrupted = 0  # the signal that stopped the run (0: none)

    # ------------------------------------------------------------------
    def step_velocity(self, out: np.ndarray) -> np.ndarray:
        """v = (u − u_{n−1})/Δt of the step just accepted (m/s) into ``out`` (a local array of
        the displacement space, ghosts included); zero before the first step."""
        out[:] = (self.u.x.array - self.u_prev2.x.array) / self.dt_prev if self.dt_prev else 0.0
        return out

    def unused_options(self) -> list:
        """``solver.petsc_options`` the SNES never read."""
        return list(self.solver.unused_options)

    def nodal_fields(self) -> list:
        """The displacement, and the velocity of the last step once a step has been taken."""
        if not self.dt_prev:
            return [self.u]
        self.step_velocity(self._velocity.x.array)
        return [self.u, self._velocity]

    def _predict(self, dt: float) -> None:
        """Initial Newton guess: linear extrapolation of the last two converged steps.

        Works on the local arrays, ghosts included, so no scatter is needed.
        """
        u, u1, u2 = self.u.x.array, self.u_prev.x.array, self.u_prev2.x.array
        u[:] = u1 + (dt / self.dt_prev) * (u1 - u2) if self.dt_prev else u1

    def step(self, dt: float) -> StepOutcome:
        """Attempt one step of size dt (s) from the committed state (collective).

        Sets the loads at t + dt, predicts, solves; on convergence commits the
        quadrature-point state, shifts the displacement history and advances t;
        otherwise restores the committed displacement.  Observing and writing
        are the caller's (:meth:`run`).
        """
        self.dt.value = dt
        self.problem.set_load(self.t + dt)
        self._predict(dt)
        with timers.region("fenicsgran: solve"):
            result = self.solver.solve()
        self.total_newton += result.iterations
        if self.solver.interrupted or not (
            result.converged and all(math.isfinite(r) for r in result.residuals)
        ):
            self.u.x.array[:] = self.u_prev.x.array
            return StepOutcome(False, dt, result)
        with timers.region("fenicsgran: commit"):
            self.qp.commit(self._commit_exprs)
        # whole local arrays (owned and ghost values): u_prev enters the rate forms
        self.u_prev2.x.array[:] = self.u_prev.x.array
        self.u_prev.x.array[:] = self.u.x.array
        self.t += dt
        self.step_count += 1
        self.dt_prev = dt
        self.last_residuals = result.residuals
        self.residual_log.append(result.residuals)
        return StepOutcome(True, dt, result)

    def _record(self, writer, outcome: StepOutcome) -> None:
        """After an accepted step: observe, append the history row, write fields when due, log."""
        result, dt = outcome.solve, outcome.dt
        with timers.region("fenicsgran: observe"):
            observed = self.problem.observe(self)
        row = {
            "step": self.step_count,
            "time": self.t,
            "dt": dt,
            **observed,
            "newton_iterations": result.iterations,
            "residual": result.residuals[-1] if result.residuals else float("nan"),
        }
        if writer:
            writer.append_history(row)
            every = self.cfg.output.xdmf_every
            if every and self.step_count % every == 0:
                writer.write_fields(self, self.t)
        log.info(
            "step %4d  t=%.4g s  dt=%.3g  %s  newton=%d  |F|=%.2e",
            self.step_count,
            self.t,
            dt,
            self.problem.progress(row),
            result.iterations,
            row["residual"],
        )

    def step_controller(self) -> StepController:
        """The adaptive step controller: the problem's nominal step, the material's bound."""
        scfg = self.cfg.solver
        _, dt0 = self.problem.time_span()
        dt_max = min(dt0 * scfg.max_dt_fraction, self.material.max_stable_dt())
        return StepController(
            dt0, dt0 * scfg.min_dt_fraction, dt_max, scfg.dt_grow, scfg.dt_cut, scfg.easy_iterations
        )

    def run(self, writer=None) -> RunStats:
        """Step to the problem's end time (collective)."""
        problem, scfg = self.problem, self.cfg.solver
        t_end, dt0 = problem.time_span()
        check_time_span(t_end, dt0)
        ctrl = self.step_controller()
        check_stable_step(t_end, dt0, ctrl.dt_max, self.material)
        start = time.perf_counter()
        converged = True
        problem.start(self)
        if writer:
            writer.write_fields(self, 0.0)
        # stages: the step lands on every breakpoint; a stage may set its own nominal step
        breakpoints = sorted(problem.breakpoints())
        stage = None
        while self.t < t_end * (1 - 1e-12):
            t_stop = next((b for b in breakpoints if b > self.t * (1 + 1e-12) + 1e-300), t_end)
            if stage != t_stop:
                stage = t_stop
                dt_stage = problem.stage_dt(self.t)
                if dt_stage is not None:
                    ctrl.reset(
                        dt_stage,
                        dt_stage * scfg.min_dt_fraction,
                        min(dt_stage * scfg.max_dt_fraction, self.material.max_stable_dt()),
                    )
            outcome = self.step(ctrl.next_dt(self.t, min(t_stop, t_end)))
            result, dt = outcome.solve, outcome.dt
            signum = self.solver.interrupted or interrupt.requested(self.comm)
            if signum:
                converged = False
                self.interrupted = signum
                self.stop_reason = interrupt.describe(signum)
                if self.comm.rank == 0:
                    log.warning(
                        "%s at t = %.6g s: stopping, writing what the run has",
                        self.stop_reason,
                        self.t,
                    )
                if outcome.accepted:
                    self._record(writer, outcome)
                break
            if not outcome.accepted:
                if self.comm.rank == 0:   # a collective outcome: said once
                    log.warning(
                        "step %d: t=%.4g dt=%.3g did not converge (reason %d, %d its); cutting",
                        self.step_count + 1,
                        self.t + dt,
                        dt,
                        result.reason,
                        result.iterations,
                    )
                if not ctrl.rejected(dt):
                    if self.comm.rank == 0:
                        log.error(
                            "step below the minimum (%.3g s): stopping at t = %.4g",
                            ctrl.dt_min,
                            self.t,
                        )
                    converged = False
                    self.stop_reason = (
                        f"no convergence: the step fell below the minimum at t = {self.t:.6g} s"
                    )
                    break
                continue
            self._record(writer, outcome)
            ctrl.accepted(result.iterations)
            reason = problem.finished(self)
            if reason:
                self.stop_reason = reason
                log.info("stopping at t = %.4g s: %s", self.t, reason)
                break
        # the last accepted state, unless already written (t = 0 at the start, or a step of the
        # output interval): the merge of the field writes refuses two at the same time
        if writer and self.step_count and (
            not self.cfg.output.xdmf_every or self.step_count % self.cfg.output.xdmf_every
        ):
            writer.write_fields(self, self.t)
        return self.run_stats(converged, start)
