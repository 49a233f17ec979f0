"""Quasi-static driver: problem + material -> forms, SNES, steps, output.

Data flow is one way: the problem supplies the mesh, spaces, boundary
conditions, loads and observables; the material supplies the stress and the
history update (written once, see :mod:`fenicsgran.materials.ops`); this
driver builds the residual with an explicit quadrature degree, lets
``ufl.derivative`` form the consistent tangent, steps in pseudo-time with the
adaptive controller and commits the quadrature-point state only when a step
converges.

Observables must read the committed ``stress`` field (``qp.functions``): the
UFL stress expression of a rate-dependent model is evaluated with
u_prev = u once a step is accepted, i.e. without its viscous part.

Quadrature-point data (history and output fields) are ``fem.Function`` s on
quadrature spaces; owned-cell slices of them are what the problems use for
observables (band detection, averages), reduced over ranks by the callers.
"""
from __future__ import annotations

import logging
import math
import time

import numpy as np
import ufl
from dolfinx import fem
from petsc4py import PETSc

from fenicsgran import compat
from fenicsgran.kinematics import BLOCK_FORMULATIONS, GRADIENTS, VOLUME_WEIGHTS
from fenicsgran.materials import MODELS
from fenicsgran.materials.ops import ufl_ops
from fenicsgran.solver import NonlinearSolver, StepController

log = logging.getLogger(__name__)


def _shape_of(expr) -> tuple:
    return tuple(expr.ufl_shape)


class QuadratureData:
    """A set of named quadrature-point functions on one mesh and quadrature degree."""

    def __init__(self, mesh, degree: int):
        self.mesh, self.degree = mesh, degree
        self.points = compat.quadrature_points(mesh, degree)
        self.nqp = self.points.shape[0]
        imap = mesh.topology.index_map(mesh.topology.dim)
        self.n_owned = imap.size_local
        self.cells = np.arange(imap.size_local + imap.num_ghosts, dtype=np.int32)
        self.functions: dict[str, fem.Function] = {}
        self._spaces: dict[tuple, object] = {}
        self._dofs: dict[tuple, np.ndarray] = {}

    def space(self, shape: tuple):
        if shape not in self._spaces:
            Q = compat.quadrature_space(self.mesh, self.degree, shape)
            self._spaces[shape] = Q
            self._dofs[shape] = compat.cell_dofs(Q)
        return self._spaces[shape]

    def add(self, name: str, shape: tuple) -> fem.Function:
        f = fem.Function(self.space(shape), name=name)
        self.functions[name] = f
        return f

    def assign(self, name: str, values: np.ndarray) -> None:
        """Set a named function from per-cell values of shape (cells, nqp * value_size)."""
        self.set_values(self.functions[name], values)

    def set_values(self, f: fem.Function, values: np.ndarray) -> None:
        """Set a function on one of these spaces from values at all local cells' points (any shape)."""
        shape = tuple(f.ufl_shape)
        bs = int(np.prod(shape)) if shape else 1
        dofs = self._dofs[shape]
        f.x.array.reshape(-1, bs)[dofs.ravel()] = values.reshape(-1, bs)

    def owned(self, name: str) -> np.ndarray:
        """Values at the owned cells' quadrature points: (owned cells * nqp, *shape)."""
        f = self.functions[name]
        shape = tuple(f.ufl_shape)
        bs = int(np.prod(shape)) if shape else 1
        dofs = self._dofs[shape][: self.n_owned]
        return f.x.array.reshape(-1, bs)[dofs.ravel()].reshape((-1,) + shape)

    def evaluate(self, expr, owned_only: bool = True) -> np.ndarray:
        """Evaluate a UFL expression at the quadrature points (owned cells by default)."""
        e = fem.Expression(expr, self.points)
        cells = self.cells[: self.n_owned] if owned_only else self.cells
        shape = _shape_of(expr)
        return compat.eval_expression(e, self.mesh, cells).reshape((-1,) + shape)


def inertia_residual(sim, density, velocity_prev, v, switch=1.0):
    """∫ ρ0 a · v dV of the backward-Euler acceleration a = ((u − u_n)/Δt − v_n)/Δt (N·m).

    Total Lagrangian: ρ0 (kg/m³) per reference volume, the driver's volume
    weight (2πR in axisymmetry).  ``velocity_prev`` is v_n, the velocity of
    the last accepted step (a Function on the displacement space, kept by the
    problem); ``switch`` (0 or 1, e.g. a Constant) turns inertia on for a
    dynamic stage.  Integrated exactly for the displacement degree (2p), so
    the mass matrix is never rank-deficient.
    """
    accel = ((sim.u - sim.u_prev) / sim.dt - velocity_prev) / sim.dt
    dx = ufl.Measure("dx", domain=sim.mesh, metadata={"quadrature_degree": 2 * sim.problem.degree})
    return switch * density * ufl.inner(accel, v) * sim.volume_weight * dx


class QuadratureLogStrain:
    """Hencky's h(F) of a general 3D F at the quadrature points, exact in the residual and the tangent.

    UFL has no closed form of ln √b that is differentiable at repeated
    eigenvalues (Cardano's eigenvalues are not), so h enters the forms as its
    linearization about the current iterate F_k,

        h(F) ≈ h_k + ∂h/∂F|_k : (F − F_k),

    with h_k = h(F_k) from the divided-difference form (2.9) and ∂h/∂F|_k from
    the Daleckii–Krein formula (:mod:`fenicsgran.materials.log_strain`),
    stored in quadrature functions and recomputed by :meth:`update` every time
    the solver sets a new iterate (``NonlinearSolver.before_assembly``).  At
    F = F_k the expression *is* h(F_k) and its UFL derivative *is* ∂h/∂F|_k, so
    the residual is exact and Newton keeps the consistent tangent.
    """

    def __init__(self, qp: QuadratureData, Fdef, u: fem.Function):
        self.qp, self.u = qp, u
        self._u_at = None   # the displacement of the stored linearization
        self.h = fem.Function(qp.space((3, 3)), name="hencky_strain_at_iterate")
        self.dh_dF = fem.Function(qp.space((9, 9)), name="hencky_tangent_at_iterate")
        self.F_k = fem.Function(qp.space((3, 3)), name="deformation_gradient_at_iterate")
        self._F_expr = fem.Expression(Fdef, qp.points)

    def expression(self, F):
        """The UFL h(F) (3×3) linearized about the stored iterate."""
        dF = F - self.F_k
        inc = ufl.dot(self.dh_dF, ufl.as_vector([dF[i, j] for i in range(3) for j in range(3)]))
        return self.h + ufl.as_matrix([[inc[3 * i + j] for j in range(3)] for i in range(3)])

    def update(self) -> None:
        """Re-linearize at the current displacement (all local cells, ghosts included).

        SNES evaluates the residual and then the Jacobian at the same iterate: the
        second call finds the stored displacement unchanged and does nothing.
        """
        from fenicsgran.materials.log_strain import hencky_strain_and_derivative
        if self._u_at is not None and np.array_equal(self._u_at, self.u.x.array):
            return
        self._u_at = self.u.x.array.copy()
        qp = self.qp
        F = compat.eval_expression(self._F_expr, qp.mesh, qp.cells).reshape(-1, 3, 3)
        with np.errstate(all="ignore"):   # an inverted trial iterate gives NaN: SNES rejects it
            h, dh = hencky_strain_and_derivative(F)
        for f, values in ((self.F_k, F), (self.h, h), (self.dh_dF, dh)):
            qp.set_values(f, values)


class Simulation:
    """One quasi-static run of ``problem`` with the model ``cfg.model``."""

    def __init__(self, cfg, problem, comm):
        self.cfg, self.problem, self.comm = cfg, problem, comm
        self.material = MODELS[cfg.model](cfg.material)
        mesh = problem.mesh
        self.mesh = mesh
        qdeg = problem.quadrature_degree
        self.V = compat.vector_space(mesh, problem.degree, dim=getattr(problem, "displacement_dim", None))
        self.u = fem.Function(self.V, name="displacement")
        self.u_prev = fem.Function(self.V)   # last converged displacement
        self.u_prev2 = fem.Function(self.V)  # the one before (predictor)
        v, du = ufl.TestFunction(self.V), ufl.TrialFunction(self.V)
        self.dx = ufl.Measure("dx", domain=mesh, metadata={"quadrature_degree": qdeg,
                                                          "quadrature_scheme": "default"})
        self.qp = QuadratureData(mesh, qdeg)
        history = {name: self.qp.add(name, shape) for name, shape in self.material.history.items()}
        self.dt = fem.Constant(mesh, PETSc.ScalarType(1.0))
        grad = GRADIENTS[problem.formulation]
        ops = ufl_ops()
        if getattr(self.material, "finite_strain", False):
            # total Lagrangian: Cauchy stress from F (and the rate from F_n), first
            # Piola–Kirchhoff P = J σ F^{-T} against the reference gradient of v
            Fdef = ufl.Identity(3) + grad(self.u)
            extra = {}
            self.log_strain = None
            if problem.formulation not in BLOCK_FORMULATIONS:
                self.log_strain = QuadratureLogStrain(self.qp, Fdef, self.u)
                self.log_strain.update()
                extra["hencky"] = self.log_strain.expression
            out = self.material.update(Fdef, ufl.Identity(3) + grad(self.u_prev), history, self.dt,
                                       strength=problem.strength_factor(), ops=ops, **extra)
            stress_measure = ufl.det(Fdef) * out["sigma"] * ufl.inv(Fdef).T
        else:
            out = self.material.update(ufl.sym(grad(self.u)), problem.initial_stress(), history,
                                       self.dt, strength=problem.strength_factor(), ops=ops)
            stress_measure = out["sigma"]
        # virtual work: the stress against the variation of the displacement gradient
        # (= grad(v) for formulations linear in u), per reference volume
        weight = VOLUME_WEIGHTS[problem.formulation](mesh, self.u)
        self.volume_weight = weight
        dgrad = ufl.derivative(grad(self.u), self.u, v)
        F = ufl.inner(stress_measure, dgrad) * weight * self.dx - problem.external_work(v)
        if hasattr(problem, "extra_residual"):   # terms that depend on u (inertia, contact, friction)
            F = F + problem.extra_residual(self, v)
        J = ufl.derivative(F, self.u, du)
        self.bcs = problem.dirichlet(self.V)
        n_dofs = self.V.dofmap.index_map.size_global * self.V.dofmap.index_map_bs
        self.n_dofs = n_dofs
        choice = cfg.solver.linear_solver
        if choice == "auto":
            choice = "mumps" if n_dofs <= cfg.solver.auto_direct_max_dofs else "gamg"
        self.linear_solver = choice
        self.solver = NonlinearSolver(F, J, self.u, self.bcs, cfg.solver, comm, linear_solver=choice)
        if getattr(self, "log_strain", None) is not None:
            self.solver.before_assembly.append(self.log_strain.update)
        # committed state: new history and output fields, evaluated after convergence
        self._commit_exprs = {}
        for name, expr in out["history"].items():
            self._commit_exprs[name] = self._compile(expr)
        fields = dict(out["fields"])
        if hasattr(problem, "output_fields"):   # fields a problem wants whatever the model
            fields.update({k: e for k, e in problem.output_fields(self).items() if k not in fields})
        for name, expr in fields.items():
            self.qp.add(name, _shape_of(expr))
            self._commit_exprs[name] = self._compile(expr)
        self.field_names = list(fields)
        self.t = 0.0
        self.step = 0
        self.total_newton = 0
        self.dt_prev = None
        self.stop_reason = None

    # ------------------------------------------------------------------
    def _compile(self, expr):
        """A compiled expression, or a constant array where UFL folded it to a constant."""
        expr = ufl.as_ufl(expr)
        if expr.ufl_domain() is None:
            value = np.full(_shape_of(expr) or (), float(expr)) if not _shape_of(expr) else np.zeros(_shape_of(expr))
            return np.tile(np.ravel(value), (len(self.qp.cells), self.qp.nqp))
        return fem.Expression(expr, self.qp.points)

    def _commit(self) -> None:
        values = {name: (e if isinstance(e, np.ndarray) else compat.eval_expression(e, self.mesh, self.qp.cells))
                  for name, e in self._commit_exprs.items()}
        for name, vals in values.items():   # assign only after all are evaluated
            self.qp.assign(name, vals)

    def step_velocity(self, out: np.ndarray) -> np.ndarray:
        """v = (u − u_{n−1})/Δt of the step just accepted (m/s) into ``out`` (a local array of
        the displacement space, ghosts included); zero before the first step."""
        out[:] = (self.u.x.array - self.u_prev2.x.array) / self.dt_prev if self.dt_prev else 0.0
        return out

    def _predict(self, dt: float) -> None:
        """Initial Newton guess: linear extrapolation of the last two converged steps.

        Works on the local arrays, ghosts included, so no scatter is needed.
        """
        u, u1, u2 = self.u.x.array, self.u_prev.x.array, self.u_prev2.x.array
        u[:] = u1 + (dt / self.dt_prev) * (u1 - u2) if self.dt_prev else u1

    def run(self, writer=None) -> dict:
        """Step to the problem's end time; returns the run statistics (collective)."""
        problem, scfg = self.problem, self.cfg.solver
        t_end, dt0 = problem.time_span()
        dt_max = min(dt0 * scfg.max_dt_fraction, self.material.max_stable_dt())
        ctrl = StepController(dt0, dt0 * scfg.min_dt_fraction, dt_max, scfg.dt_grow,
                              scfg.dt_cut, scfg.easy_iterations)
        start = time.perf_counter()
        converged = True
        self.last_residuals = []
        self.residual_log = []   # SNES residual norms of every accepted step
        problem.start(self)
        if writer:
            writer.write_fields(self, 0.0)
        # stages: the step lands on every breakpoint; a stage may set its own nominal step
        breakpoints = sorted(getattr(problem, "breakpoints", lambda: [])())
        stage_dt = getattr(problem, "stage_dt", None)
        stage = None
        while self.t < t_end * (1 - 1e-12):
            t_stop = next((b for b in breakpoints if b > self.t * (1 + 1e-12) + 1e-300), t_end)
            if stage_dt is not None and stage != t_stop:
                stage = t_stop
                dt_stage = stage_dt(self.t)
                ctrl.reset(dt_stage, dt_stage * scfg.min_dt_fraction,
                           min(dt_stage * scfg.max_dt_fraction, self.material.max_stable_dt()))
            dt = ctrl.next_dt(self.t, min(t_stop, t_end))
            self.dt.value = dt
            problem.set_load(self.t + dt)
            self._predict(dt)
            result = self.solver.solve()
            self.total_newton += result.iterations
            finite = all(math.isfinite(r) for r in result.residuals)
            if not (result.converged and finite):
                log.warning("step %d: t=%.4g dt=%.3g did not converge (reason %d, %d its); cutting",
                            self.step + 1, self.t + dt, dt, result.reason, result.iterations)
                self.u.x.array[:] = self.u_prev.x.array
                if not ctrl.rejected():
                    log.error("step below the minimum (%.3g s): stopping at t = %.4g", ctrl.dt_min, self.t)
                    converged = False
                    self.stop_reason = f"no convergence: the step fell below the minimum at t = {self.t:.6g} s"
                    break
                continue
            self._commit()
            # whole local arrays (owned and ghost values): u_prev enters the rate forms
            self.u_prev2.x.array[:] = self.u_prev.x.array
            self.u_prev.x.array[:] = self.u.x.array
            self.t += dt
            self.step += 1
            self.dt_prev = dt
            self.last_residuals = result.residuals
            self.residual_log.append(result.residuals)
            row = {"step": self.step, "time": self.t, "dt": dt, **problem.observe(self),
                   "newton_iterations": result.iterations,
                   "residual": result.residuals[-1] if result.residuals else float("nan")}
            if writer:
                writer.append_history(row)
                every = self.cfg.output.xdmf_every
                if every and self.step % every == 0:
                    writer.write_fields(self, self.t)
            log.info("step %4d  t=%.4g s  dt=%.3g  %s  newton=%d  |F|=%.2e", self.step, self.t, dt,
                     problem.progress(row), result.iterations, row["residual"])
            ctrl.accepted(result.iterations)
            reason = problem.finished(self) if hasattr(problem, "finished") else None
            if reason:
                self.stop_reason = reason
                log.info("stopping at t = %.4g s: %s", self.t, reason)
                break
        if writer and (not self.cfg.output.xdmf_every or self.step % self.cfg.output.xdmf_every):
            writer.write_fields(self, self.t)
        return {"steps": self.step, "newton_iterations": self.total_newton, "converged": converged,
                "wall_time_s": time.perf_counter() - start, "final_time": self.t,
                "stop_reason": self.stop_reason}


def execute(cfg, outdir: str, comm) -> dict:
    """Build the problem, run it, write every output; returns summary.json's content.

    Whatever happens after the mesh is built, the history and fields written
    so far stay on disk and ``summary.json`` is written, with
    ``"converged": false`` if the run did not reach its end (an exception is
    re-raised after that).
    """
    from fenicsgran.output import RunWriter
    from fenicsgran.problems import PROBLEMS

    start = time.perf_counter()
    problem = PROBLEMS[cfg.problem].problem_class()(cfg, comm)
    writer = RunWriter(outdir, cfg.problem, comm)
    sim = Simulation(cfg, problem, comm)
    cells = comm.allreduce(problem.mesh.topology.index_map(problem.mesh.topology.dim).size_local)
    summary = {"problem": cfg.problem, "model": cfg.model, "config": cfg.as_dict(),
               "mesh": {"cells": cells, "dofs": sim.n_dofs}, "mpi_ranks": comm.size,
               "linear_solver": sim.linear_solver,
               "steps": 0, "newton_iterations": 0, "wall_time_s": None, "converged": False,
               "results": {}}
    log.info("%s with %s: %d cells, %d dofs, %d rank(s), %s", cfg.problem, cfg.model, cells,
             sim.n_dofs, comm.size, sim.linear_solver)
    try:
        stats = sim.run(writer)
        summary.update({k: stats[k] for k in ("steps", "newton_iterations", "converged")})
        summary["results"] = problem.results(sim)
    except BaseException:
        summary.update(steps=sim.step, newton_iterations=sim.total_newton, converged=False,
                       error="run aborted by an exception; results so far are in history.csv")
        raise
    finally:
        summary["wall_time_s"] = time.perf_counter() - start
        writer.close()
        writer.write_summary(summary)
    if cfg.output.plots:
        problem.plots(writer, summary["results"])
    return summary
