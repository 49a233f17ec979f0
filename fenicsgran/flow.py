"""The flow driver: steady Eulerian velocity–pressure flow of a model's flowing limit.

Unknowns on a fixed mesh: the velocity v (P2) and the pressure p (P1,
Taylor–Hood; p = −tr σ/3, compression positive).  Steady momentum with
inertia and the isochoric constraint,

    ρ (v·∇)v = ∇·σ + ρ g,   ∇·v = 0,   σ = −p I + 2 η_eff D,   D = sym ∇v,

with the model's critical-state law (:class:`~fenicsgran.materials.base.FlowingLaw`)
regularized in its rigid zones as in Chauchat & Médale 2014, on the strain-rate magnitude
γ̇ = √(2 D:D) (hoop rate included): γ̇ → √(γ̇² + δ²),

    η_eff = μ ⟨p + H⟩₊ / √(γ̇² + δ²) + η,

δ in 1/s.  ``⟨·⟩₊`` is a smooth positive part (width ``p_eps``, Pa).  With
``loading.nonlocal_length`` ℓ > 0 the yield stress takes the non-local pressure p̃,
p̃ − ℓ²∇²p̃ = p (p̃ = p on the free surfaces), solved with v and p
(:meth:`SteadyFlow._nonlocal_dirichlet`).  The steady state is reached from rest by continuation
(:meth:`SteadyFlow.run`): a cold-start Newton solve at a large δ0 (the problem's strain-rate
scale) and Stokes viscosity η0 ≥ η — pseudo-time backward-Euler steps ρ(v − vₙ)/Δt with a
growing Δt if it fails — then δ and η decrease geometrically to their targets (δ waits at 2
δ_target until η is at its own), each a Newton solve from the last; a failed Newton solve is
retried from the same state by frozen-viscosity (Picard) iterations followed by Newton, then
with a smaller ratio, then by pseudo-time steps; a run that cannot continue stops and keeps its
last converged state, with ``steady: false`` (short of the target δ, whatever its monitor Q
did over its last halving of δ, :meth:`SteadyFlow.steady_check`).
History rows are continuation steps (``time`` is the step number).  Derivation of the laws
and the numerics: docs/hopper_flow.md.
"""

from __future__ import annotations

import contextlib
import logging
import math
import time

import numpy as np
import ufl
from dolfinx import fem
from mpi4py import MPI
from petsc4py import PETSc

from fenicsgran import compat, interrupt, timers
from fenicsgran.driver import Driver, RunStats
from fenicsgran.quadrature import QuadratureData
from fenicsgran.schema import field_bounds
from fenicsgran.solver import NonlinearSolver

log = logging.getLogger(__name__)

FLOW_SOLVER_OPTIONS = {"mat_mumps_icntl_14": 200, "mat_mumps_icntl_24": 1}
"""MUMPS work-space and null-pivot detection for the saddle-point Jacobians."""


def smooth_positive_part(x, width):
    """⟨x⟩₊ ≈ (x + √(x² + width²))/2: the positive part, smooth over ``width`` (same unit as x)."""
    return 0.5 * (x + ufl.sqrt(x * x + width**2))


ELLIPTICITY_RULE = (
    "margin = max over the directions n of det A(n)/η_eff, A the principal symbol of the steady "
    "equations (momentum and ∇·v = 0) for a short wave of normal n in the plane of the flow; "
    "−1 for a Newtonian fluid, ≥ 0 where ellipticity is lost (a velocity gradient can jump "
    "across a line: the steady flow equations are ill-posed there)"
)


def ellipticity_margin(D00, D01, D11, hoop, p, *, friction, adhesion, viscosity,
                       regularization, pressure_width):
    """Loss of ellipticity of the steady flow equations of the regularized flowing law (numpy).

    Arguments: the in-plane strain rate D (1/s; components xx, xy, yy, or rr, rz, zz), the hoop
    rate v_r/r (0 in plane flow), the pressure p (Pa, compression positive) at the points, and
    the law (μ, H in Pa, η in Pa·s, δ in 1/s, the width of ⟨·⟩₊ in Pa; see
    :meth:`SteadyFlow.effective_viscosity`).  Returns the dimensionless margin of
    :data:`ELLIPTICITY_RULE` at each point.

    Derivation.  Linearize σ = −p I + 2 η_eff(γ̇, p) D about the state and look for
    v' = V e^{ik n·x}, p' = ik Π e^{ik n·x} with k → ∞; inertia, the hoop terms and the walls are
    of lower order, and ∇·v' = 0 makes V = V t, t ⊥ n.  With d_n = n·D·n, d_t = t·D·n,
    a = (4/γ̇) ∂η_eff/∂γ̇ = −4 μ P/γ̇_δ³ and b = 2 ∂η_eff/∂p = 2 μ P′/γ̇_δ
    (P = ⟨p + H⟩₊, γ̇_δ = √(γ̇² + δ²)), the tangential and normal momentum give

        det A(n) = η_eff (b d_n − 1) − a d_t².

    Writing D = m I + g (e1⊗e1 − e2⊗e2) in its principal axes (m = tr D/2 = −v_r/(2r) in the
    cone, 0 in plane flow), d_n = m + g cos 2θ, d_t = −g sin 2θ, det/η_eff is a concave
    quadratic in c = cos 2θ, b m − 1 + β c + α (1 − c²) with α = |a| g²/η_eff, β = b g; its
    largest value on [−1, 1] is b m − 1 + α + β²/(4α) when β ≤ 2α, else b(m + g) − 1.

    Unregularized plane flow (δ → 0): α = 1 − r, β = μ with r = η/η_eff = ηγ̇/(μP + ηγ̇), so
    ellipticity is lost where μ² ≥ 4 r (1 − r) — the criterion of Barker, Schaeffer, Bohórquez &
    Gray (2015, "Well-posed and ill-posed behaviour of the μ(I)-rheology for granular flow"),
    4c² − 4c + μ²(1 − c/2)² > 0 with c = Iμ′/μ, for this law's rate sensitivity r and its
    pressure sensitivity μ (μ(I) has μ(1 − c/2)).  Where the viscous stress ηγ̇ is small beside
    μP the flowing law is ill-posed, as the rate-independent one is (Schaeffer 1987); in the
    regularized rigid zones (γ̇ ≪ δ) α → (γ̇/γ̇_δ)², β → μ γ̇/γ̇_δ and ellipticity holds.  For the
    axisymmetric (meridional) waves only; the steady axisymmetric problem has no others.
    """
    x = np.asarray(p, dtype=float) + adhesion
    root = np.sqrt(x * x + pressure_width**2)
    confining = 0.5 * (x + root)
    slope = 0.5 * (1.0 + x / root)
    rate = np.sqrt(2.0 * (D00**2 + 2.0 * D01**2 + D11**2 + hoop**2) + regularization**2)
    eta = np.maximum(friction * confining / rate + viscosity, 1e-300)
    m = 0.5 * (D00 + D11)
    g = np.hypot(0.5 * (D00 - D11), D01)
    alpha = 4.0 * friction * confining * g**2 / (rate**3 * eta)
    b = 2.0 * friction * slope / rate
    beta = b * g
    with np.errstate(divide="ignore", invalid="ignore"):
        inner = b * m - 1.0 + alpha + beta**2 / (4.0 * alpha)
    return np.where((alpha > 0.0) & (beta <= 2.0 * alpha), inner, b * (m + g) - 1.0)


#: d ln(monitor)/d ln δ from which a "flow" is the creep of a rigid body (see creep_exponent)
ARREST_EXPONENT = 0.8


def creep_exponent(monitor_ref, monitor, delta_ref, delta):
    """s = d ln(monitor)/d ln δ between two continuation states (None where either monitor is
    not positive).  Where the whole material is rigid (the stress inside the yield cone
    everywhere, e.g. an arch over the outlet) the regularized law is a Newtonian fluid of
    viscosity μ⟨p + H⟩₊/δ, so a rate of flow scales as δ: s → 1.  A developed flow keeps its rate
    as δ → 0: s → 0.  ``ARREST_EXPONENT`` (0.8) separates the two."""
    if monitor_ref <= 0.0 or monitor <= 0.0 or delta_ref == delta:
        return None
    return math.log(monitor / monitor_ref) / math.log(delta / delta_ref)


def retry_ratio(ratio: float, state: tuple, failed: tuple, targets: tuple) -> float:
    """The continuation ratio after a failed step (δ and η are both multiplied by it, each
    clamped at its target): √ratio, unless the step at √ratio would be the failed one again,
    i.e. every quantity that moved was clamped at its target (δ = 0.012 → 0.01 at ratio ½:
    √½ gives 0.0085, clamped to 0.01 again).  Then the square root of the failed step's largest
    own ratio (0.01/0.012 → 0.913), so that the next step is smaller in everything that moved.
    ``state``, ``failed``, ``targets``: (δ, η) before the step, of the failed step, and their
    targets (1/s, Pa·s)."""
    candidate = math.sqrt(ratio)
    again = all(max(value * candidate, target) == tried
                for value, tried, target in zip(state, failed, targets))
    if not again:
        return candidate
    moved = [tried / value for value, tried in zip(state, failed) if tried < value * (1 - 1e-12)]
    return math.sqrt(max([ratio, *moved]))


class SteadyFlow(Driver):
    """Steady flow of ``problem`` (a :class:`~fenicsgran.problems.base.FlowProblem`)."""

    def __init__(self, cfg, problem, comm):
        self.cfg, self.problem, self.comm = cfg, problem, comm
        self.material = problem.material
        self.law = self.material.flowing_limit()
        self.density = self.law.density or problem.bulk_density()
        mesh = problem.mesh
        self.mesh = mesh
        self.axisymmetric = problem.formulation == "axisymmetric"
        self._hoop_on_axis = False   # see hoop_rate_on_the_axis
        # a non-local pressure p̃ = p + e in the yield stress: e, a third (P1) field
        self.nonlocal_length = cfg.loading.nonlocal_length
        self.has_nonlocal_pressure = self.nonlocal_length > 0.0
        self.W = compat.taylor_hood_space(mesh, extra_scalars=int(self.has_nonlocal_pressure))
        self.w = fem.Function(self.W, name="state")
        self.w_n = fem.Function(self.W)  # the last pseudo-time level
        self.V, self._v_dofs = self.W.sub(0).collapse()
        self.Q, self._p_dofs = self.W.sub(1).collapse()
        self.velocity = fem.Function(self.V, name="velocity")
        self.pressure = fem.Function(self.Q, name="pressure")
        S = PETSc.ScalarType
        lc = cfg.loading

        def const(value):
            return fem.Constant(mesh, S(value))

        self.friction = const(self.law.friction)
        self.adhesion = const(self.law.adhesion)
        self.viscosity = const(self.law.viscosity)  # the Stokes part; continued from above
        self.regularization = const(self.start_regularization())  # δ, 1/s
        self.inverse_dt = const(0.0)  # 1/Δt of a pseudo-time step (0: steady)
        self.rho = const(self.density)
        self.pressure_width = const(lc.pressure_smoothing)
        self.dx = ufl.Measure(
            "dx", domain=mesh, metadata={"quadrature_degree": problem.quadrature_degree}
        )
        parts = ufl.split(self.w)
        v, p = parts[:2]
        self.v, self.p = v, p
        # e = p̃ − p of the non-local pressure (:meth:`_nonlocal_dirichlet`), or None
        self.nonlocal_correction = parts[2] if self.has_nonlocal_pressure else None
        self.w_frozen = fem.Function(self.W)   # the state η_eff is frozen at (Picard operator)
        self._frozen = False
        self.eta_eff = self.effective_viscosity(v, p)
        self.nonlocal_ell = const(self.nonlocal_length)
        F = self._residual()
        self._frozen = True    # the same residual with η_eff of w_frozen: its derivative is the
        F_picard = self._residual()   # Picard (frozen-viscosity) operator
        self._frozen = False
        J = ufl.derivative(F, self.w, ufl.TrialFunction(self.W))
        J_picard = ufl.derivative(F_picard, self.w, ufl.TrialFunction(self.W))
        self.bcs = problem.velocity_dirichlet(self.W) + self._nonlocal_dirichlet()
        self.n_dofs = self.W.dofmap.index_map.size_global * self.W.dofmap.index_map_bs
        self.linear_solver = "mumps"
        self.solver = NonlinearSolver(
            F,
            J,
            self.w,
            self.bcs,
            cfg.solver,
            comm,
            linear_solver="mumps",
            extra_defaults=FLOW_SOLVER_OPTIONS,
        )
        # the exact residual with the frozen-viscosity operator: linear convergence, but a
        # larger basin than Newton's where plug boundaries cross elements
        self.picard = NonlinearSolver(
            F, J_picard, self.w, self.bcs, cfg.solver, comm, linear_solver="mumps",
            extra_defaults={**FLOW_SOLVER_OPTIONS, "snes_linesearch_type": "basic"},
            prefix="fenicsgran_picard_")
        self.picard.before_assembly.append(self._freeze_viscosity)
        # output fields at the quadrature points (evaluated after every accepted solve)
        self.qp = QuadratureData(mesh, problem.quadrature_degree,
                                 max_degree=field_bounds(cfg.mesh, "quadrature_degree")[1])
        # the stagnation scale: the mean speed Q_v/A(y) through the point's cross-section (Q_v
        # set before each commit).  Not the outlet's: in a cone that is (B/D)² times the bin's.
        self.volume_rate_scale = const(1.0)
        height = ufl.SpatialCoordinate(mesh)[1]
        local_mean_speed = self.volume_rate_scale / problem.cross_section_area(height)
        speed = ufl.sqrt(ufl.dot(v, v))
        fields = {
            "strain_rate": ufl.sqrt(self.strain_rate_squared(v)),
            "effective_viscosity": self.eta_eff,
            "speed": speed,
            "stagnant": ufl.conditional(
                ufl.lt(speed, lc.stagnant_fraction * local_mean_speed), 1.0, 0.0
            ),
        }
        if self.has_nonlocal_pressure:
            fields["nonlocal_pressure"] = p + self.nonlocal_correction
        fields.update(problem.output_fields(self))
        D, hoop, _ = self.kinematics(v)
        # the state the ellipticity margin is computed from (numpy, after each commit)
        symbol_state = {"symbol_state": ufl.as_vector([D[0, 0], D[0, 1], D[1, 1], hoop, p])}
        self.qp.add_fields({**fields, **symbol_state})
        self.qp.add("ellipticity_margin", ())
        self._commit_exprs = self.qp.compile_together({**fields, **symbol_state})
        self.field_names = list(fields) + ["ellipticity_margin"]
        self.t = 0.0
        self.step_count = 0
        self.total_newton = 0
        self.stop_reason = None
        self.interrupted = 0
        self.continuation = []  # one record per accepted continuation step
        self.steady, self.steady_detail, self.monitor_change = False, None, None
        self.monitor_exponent, self.arrested = None, False

    def _residual(self):
        """The steady (or pseudo-time) residual in (w, q) of the current state (UFL form)."""
        v, p = self.v, self.p
        v_n = ufl.split(self.w_n)[0]
        tests = ufl.TestFunctions(self.W)
        wv, q = tests[:2]
        r = self.radius()
        D, hoop, div = self.kinematics(v)
        eta = self.effective_viscosity(v, p)
        sigma = -p * ufl.Identity(2) + 2.0 * eta * D
        F = (self.rho * ufl.dot(ufl.grad(v) * v, wv)
             + self.rho * self.inverse_dt * ufl.dot(v - v_n, wv)
             + ufl.inner(sigma, ufl.grad(wv))
             - self.rho * ufl.dot(self.problem.gravity_vector(), wv)
             - q * div) * r * self.dx
        if self.axisymmetric:   # the hoop stress −p + 2η_eff v_r/r on the hoop rate w_r/r
            F += (-p + 2.0 * eta * hoop) * wv[0] / ufl.SpatialCoordinate(self.mesh)[0] * r * self.dx
        if self.has_nonlocal_pressure:   # p̃ = p + e, p̃ − ℓ²∇²p̃ = p (:meth:`_nonlocal_dirichlet`)
            e, q_e = self.nonlocal_correction, tests[2]
            F += (e * q_e + self.nonlocal_ell**2 * ufl.inner(ufl.grad(p + e), ufl.grad(q_e))) \
                * r * self.dx
        boundary = self.problem.boundary_residual(self, v, p, wv, q)
        return F if boundary is None else F + boundary

    def _freeze_viscosity(self) -> None:
        self.w_frozen.x.array[:] = self.w.x.array

    # --- the law (UFL) ------------------------------------------------------
    def radius(self):
        """The volume weight per unit mesh measure: r in axisymmetry (2π dropped), else 1."""
        return ufl.SpatialCoordinate(self.mesh)[0] if self.axisymmetric else 1.0

    def kinematics(self, v):
        """(D = sym ∇v, the hoop rate v_r/r (0 in plane flow), div v), 1/s."""
        D = ufl.sym(ufl.grad(v))
        if self.axisymmetric:
            r = ufl.SpatialCoordinate(self.mesh)[0]
            hoop = v[0] / r
            if self._hoop_on_axis:
                hoop = ufl.conditional(ufl.gt(r, 1e-12), v[0] / ufl.max_value(r, 1e-12),
                                       ufl.grad(v)[0, 0])
            return D, hoop, ufl.tr(D) + hoop
        return D, 0.0, ufl.tr(D)

    @contextlib.contextmanager
    def hoop_rate_on_the_axis(self):
        """Within: the expressions built take the hoop rate's limit on the axis, v_r/r → ∂v_r/∂r,
        for fields evaluated at points on it (a DG1 interpolation), where v_r/r is 0/0.  The
        residual's quadrature points never lie on the axis and do not need it."""
        self._hoop_on_axis = True
        try:
            yield
        finally:
            self._hoop_on_axis = False

    def strain_rate_squared(self, v):
        """γ̇² = 2 D:D (with the hoop rate), 1/s²."""
        D, hoop, _ = self.kinematics(v)
        return 2.0 * (ufl.inner(D, D) + hoop * hoop)

    def effective_viscosity(self, v, p):
        """η_eff = μ ⟨p + H⟩₊/√(γ̇² + δ²) + η (Pa·s): the regularized flowing law of the state
        (v, p) (while the Picard operator is built: of the frozen state).  With a non-local
        length ℓ > 0 the yield stress takes the state's non-local pressure p̃ = p + e instead of
        p (:meth:`_nonlocal_dirichlet`; docs/hopper_flow.md)."""
        e = self.nonlocal_correction
        if self._frozen:
            v, p, *rest = ufl.split(self.w_frozen)
            e = rest[0] if rest else None
        if e is not None:
            p = p + e
        confining = smooth_positive_part(p + self.adhesion, self.pressure_width)
        return (
            self.friction
            * confining
            / ufl.sqrt(self.strain_rate_squared(v) + self.regularization**2)
            + self.viscosity
        )

    def _nonlocal_dirichlet(self) -> list:
        """e = 0, i.e. p̃ = p, on the problem's ``local_pressure_facets``.

        The non-local pressure p̃ = p + e solves p̃ − ℓ²∇²p̃ = p (weighted by r in axisymmetry)
        with p̃ = p on those facets (the free surfaces: the outlet, the fed top) and
        ∂p̃/∂n = 0 on the other boundaries; in the weak form ∫ e q + ℓ² ∇(p + e)·∇q = 0 for
        q = 0 on those facets.
        As ℓ → 0, e → 0 and the local law returns exactly.  The point is the short waves: a
        pressure wave of wavenumber k enters the yield stress reduced by 1/(1 + ℓ²k²), so the
        pressure sensitivity b of :func:`ellipticity_margin` vanishes for kℓ ≫ 1 and the symbol
        of those waves is the Bingham fluid's, elliptic.  ℓ is a length of the material (a few
        grain diameters, as the cooperativity length of non-local granular rheologies)."""
        if not self.has_nonlocal_pressure:
            return []
        We = self.W.sub(2)
        Q, _ = We.collapse()
        facets = self.problem.local_pressure_facets()
        dofs = fem.locate_dofs_topological((We, Q), self.mesh.topology.dim - 1, facets)
        return [fem.dirichletbc(fem.Function(Q), dofs, We)]

    def stress(self, v, p):
        """Cauchy stress of the state (v, p), in-plane 2×2 (Pa, tension positive)."""
        D, _, _ = self.kinematics(v)
        return -p * ufl.Identity(2) + 2.0 * self.effective_viscosity(v, p) * D

    def hoop_stress(self, v, p):
        """σ_θθ = −p + 2η_eff v_r/r (axisymmetric), σ_zz = −p (plane flow), Pa."""
        _, hoop, _ = self.kinematics(v)
        return -p + 2.0 * self.effective_viscosity(v, p) * hoop

    def start_regularization(self) -> float:
        """δ0 (1/s): ``loading.start_regularization`` times the problem's strain-rate scale
        (√(g/D) for a hopper), or the target if larger.  A δ0 of the order of the flow's own
        strain rate starts the continuation in the creep regime, where Q falls as δ falls; at
        high friction it may then follow a nearly arrested branch to its end instead of the
        flowing one (docs/hopper_flow.md, "Known limits")."""
        lc = self.cfg.loading
        return max(lc.start_regularization * self.problem.strain_rate_scale(), lc.regularization)

    # --- solves ---------------------------------------------------------------
    def _solve(self, max_it=None):
        """One Newton solve from the current state; (converged, iterations)."""
        result = self.solver.solve(max_it=max_it)
        self.total_newton += result.iterations
        ok = result.converged and all(math.isfinite(r) for r in result.residuals)
        return ok and not self.solver.interrupted, result.iterations

    def picard_then_newton(self, iterations: int) -> tuple:
        """Frozen-viscosity (Picard) iterations from the current state, then Newton from where they
        got: (converged, iterations)."""
        result = self.picard.solve(max_it=iterations)
        self.total_newton += result.iterations
        if self.picard.interrupted:
            self.solver.interrupted = self.picard.interrupted
            return False, result.iterations
        if not all(math.isfinite(r) for r in result.residuals):
            return False, result.iterations
        ok, its = self._solve()
        return ok, result.iterations + its

    def pseudo_time(self, dt0: float, max_steps: int) -> tuple:
        """Backward-Euler steps ρ(v − vₙ)/Δt from the current state, Δt ×2 after easy steps and
        ÷4 on failure; the steady solve from each converged step once Δt ≥
        ``loading.pseudo_time_steady``, and after the last step whatever Δt it reached (a short
        fall-back, e.g. 3 steps from 1 s, ends below 10 s).  A steady solve that fails goes
        back to the pseudo-time step it started from, so that the next step moves on from
        there; (converged, iterations)."""
        lc = self.cfg.loading
        dt, its_total = dt0, 0
        for step in range(max_steps):
            self.w_n.x.array[:] = self.w.x.array
            self.inverse_dt.value = 1.0 / dt
            ok, its = self._solve()
            its_total += its
            if self.solver.interrupted:
                break
            if not ok:
                self.w.x.array[:] = self.w_n.x.array
                dt *= 0.25
                if dt < 1e-7:
                    break
                continue
            if dt >= lc.pseudo_time_steady or step == max_steps - 1:
                transient = self.w.x.array.copy()
                self.inverse_dt.value = 0.0
                ok, steady_its = self._solve()
                its_total += steady_its
                if ok:
                    return True, its_total
                if self.solver.interrupted:
                    break
                self.w.x.array[:] = transient
            dt = min(
                dt * (2.0 if its <= self.cfg.solver.easy_iterations else 1.0), lc.pseudo_time_steady
            )
        self.inverse_dt.value = 0.0
        return False, its_total

    def nodal_fields(self) -> list:
        """Velocity (m/s) and pressure (Pa, compression positive) of the current state."""
        self.velocity.x.array[:] = self.w.x.array[self._v_dofs]
        self.pressure.x.array[:] = self.w.x.array[self._p_dofs]
        return [self.velocity, self.pressure]

    def unused_options(self) -> list:
        """``solver.petsc_options`` the SNES never read (the Picard solver's copies are
        discarded when it never ran)."""
        self.picard.discard_unread_options()
        return list(self.solver.unused_options)

    def steady_check(self) -> tuple:
        """(steady, why): the last solve converged (it did, to be here) and the problem's
        ``steady_monitor`` changed by at most ``loading.steady_tolerance`` over the last halving
        of δ (between the final state and the last one at δ ≥ 2 δ_final and the same η)."""
        key, tol = self.problem.steady_monitor, self.cfg.loading.steady_tolerance
        rows = self.continuation
        final = rows[-1]
        if final["viscosity"] > self.law.viscosity * (1 + 1e-9):
            self.monitor_change = None
            return False, (
                f"the viscosity continuation stopped at η = {final['viscosity']:.4g} Pa·s, "
                f"above the model's {self.law.viscosity:g}"
            )
        earlier = [r for r in rows[:-1] if r["regularization"] >= 1.99 * final["regularization"]
                   and r["viscosity"] <= final["viscosity"] * (1 + 1e-9)]
        if not earlier:
            self.monitor_change = None
            return False, (f"no state at twice the final δ (and the final viscosity) to compare "
                           f"{key} with")
        ref = earlier[-1][key]
        self.monitor_change = (
            abs(final[key] - ref) / abs(final[key]) if final[key] else float("inf")
        )
        why = (
            f"{key} changed by {self.monitor_change:.3%} between δ = "
            f"{earlier[-1]['regularization']:.3g} and {final['regularization']:.3g} 1/s "
            f"(tolerance {tol:g})"
        )
        self.monitor_exponent = creep_exponent(
            ref, final[key], earlier[-1]["regularization"], final["regularization"]
        )
        self.arrested = (
            self.monitor_exponent is not None and self.monitor_exponent >= ARREST_EXPONENT
        )
        if self.arrested:
            why = (
                f"no flow: {key} scales as δ^{self.monitor_exponent:.2f} between δ = "
                f"{earlier[-1]['regularization']:.3g} and {final['regularization']:.3g} 1/s "
                f"(≥ δ^{ARREST_EXPONENT:g}): the material is rigid — it arches — and the "
                f"computed {key} is the creep of the regularization"
            )
        return self.monitor_change <= tol and not self.arrested, why

    def regularization_report(self) -> dict:
        """δ and η reached and aimed at, the start, the monitor's change over the last halving."""
        lc = self.cfg.loading
        return {
            "delta": float(self.regularization.value),
            "delta_target": lc.regularization,
            "delta_start": self.start_regularization(),
            "target_reached": bool(
                float(self.regularization.value) <= lc.regularization * (1 + 1e-9)
            ),
            "viscosity": float(self.viscosity.value),
            "viscosity_target": self.law.viscosity,
            "monitor": self.problem.steady_monitor,
            "monitor_change_last_halving": self.monitor_change,
            "monitor_delta_exponent": self.monitor_exponent,
            "arrested": bool(self.arrested),
            "steady_detail": self.steady_detail,
            "pressure_smoothing_Pa": lc.pressure_smoothing,
            "nonlocal_length_m": self.nonlocal_length,
            "rule": ("η_eff = μ⟨p̃ + H⟩₊/√(γ̇² + δ²) + η, p̃ − ℓ²∇²p̃ = p"
                     if self.has_nonlocal_pressure else "η_eff = μ⟨p + H⟩₊/√(γ̇² + δ²) + η"),
        }

    def law_report(self) -> dict:
        """The flowing law used: friction, adhesion (Pa), viscosity (Pa·s), density (kg/m³)."""
        return {
            "friction": self.law.friction,
            "adhesion": self.law.adhesion,
            "viscosity": self.law.viscosity,
            "density": self.density,
            "origin": self.law.origin,
        }

    def _commit(self) -> None:
        self.volume_rate_scale.value = max(self.problem.volume_rate(), 1e-300)
        self.qp.commit(self._commit_exprs)
        state = self.qp.cell_values("symbol_state")
        margin = ellipticity_margin(*(state[..., i] for i in range(5)), **self._law_constants())
        self.qp.assign("ellipticity_margin", margin)

    def _law_constants(self) -> dict:
        """The regularized law's current constants (keywords of :func:`ellipticity_margin`)."""
        return {"friction": float(self.friction.value), "adhesion": float(self.adhesion.value),
                "viscosity": float(self.viscosity.value),
                "regularization": float(self.regularization.value),
                "pressure_width": float(self.pressure_width.value)}

    def ellipticity_report(self, flowing) -> dict:
        """Where the steady equations have lost ellipticity (:func:`ellipticity_margin` ≥ 0):
        volume fractions of the domain and of the flowing points (``flowing``: a boolean per owned
        quadrature point), and the median margin of the flowing points (collective)."""
        w = self.qp.point_volumes(self.radius())
        margin = self.qp.owned("ellipticity_margin").ravel()
        lost = margin >= 0.0

        def total(x):
            return self.comm.allreduce(float(x), op=MPI.SUM)

        flowing_margins = np.concatenate(self.comm.allgather(margin[flowing]))
        volume, flowing_volume = total(w.sum()), total(w[flowing].sum())
        return {
            "lost_fraction": total(w[lost].sum()) / volume,
            "lost_fraction_of_flowing": (total(w[lost & flowing].sum()) / flowing_volume
                                         if flowing_volume > 0 else None),
            "median_margin_flowing": (float(np.median(flowing_margins))
                                      if flowing_margins.size else None),
            "max_margin": self.comm.allreduce(float(margin.max(initial=-np.inf)), op=MPI.MAX),
            "rule": ELLIPTICITY_RULE,
        }

    def _accept(self, writer, its: int, kind: str) -> None:
        """A converged continuation step: commit, observe, record, log."""
        self.step_count += 1
        self.t = float(self.step_count)
        with timers.region("fenicsgran: commit"):
            self._commit()
        row = {
            "step": self.step_count,
            "time": self.t,
            "dt": 1.0,
            "regularization": float(self.regularization.value),
            "viscosity": float(self.viscosity.value),
            **self.problem.observe(self),
            "newton_iterations": its,
            "residual": self.solver.last_residual,
            "kind": kind,
        }
        self.continuation.append(row)
        if writer:
            writer.append_history(row)
        log.info(
            "step %3d  δ=%.3g 1/s  η=%.3g Pa·s  %s  newton=%d (%s)",
            self.step_count,
            row["regularization"],
            row["viscosity"],
            self.problem.progress(row),
            its,
            kind,
        )

    def run(self, writer=None) -> RunStats:
        """Continuation from rest to the steady state at the target δ and η (collective)."""
        lc, problem = self.cfg.loading, self.problem
        start = time.perf_counter()
        problem.start(self)
        eta_target, delta_target = self.law.viscosity, lc.regularization
        delta = self.start_regularization()
        eta = max(eta_target, lc.viscosity_start)
        self.regularization.value, self.viscosity.value = delta, eta
        converged = True
        # cold start: Newton from rest, else pseudo-time steps from rest
        ok, its = self._solve(max_it=max(50, self.cfg.solver.snes_max_it))
        kind = "cold start"
        if not ok and not self.solver.interrupted:
            self.w.x.array[:] = 0.0
            ok, its2 = self.pseudo_time(lc.pseudo_time_step, lc.pseudo_time_max_steps)
            its, kind = its + its2, "cold start (pseudo-time)"
        if ok:
            self._accept(writer, its, kind)
        ratio = lc.continuation_ratio
        stalled = False
        while ok and (delta > delta_target * (1 + 1e-12) or eta > eta_target * (1 + 1e-12)):
            signum = interrupt.requested(self.comm)
            if signum:
                self.solver.interrupted = signum
                break
            # δ waits at 2 δ_target until η has reached its target, so that the steady check
            # finds the state at twice the final δ and the final η
            delta_floor = min(delta, delta_target if eta <= eta_target * (1 + 1e-12)
                              else 2.0 * delta_target)
            new_delta, new_eta = max(delta * ratio, delta_floor), max(eta * ratio, eta_target)
            saved = self.w.x.array.copy()
            self.regularization.value, self.viscosity.value = new_delta, new_eta
            step_ok, its = self._solve()
            kind = f"ratio {ratio:.3g}"
            if not step_ok and not self.solver.interrupted and lc.picard_iterations:
                self.w.x.array[:] = saved
                step_ok, its2 = self.picard_then_newton(lc.picard_iterations)
                its, kind = its + its2, f"ratio {ratio:.3g}, Picard + Newton"
            if not step_ok and not self.solver.interrupted:
                self.w.x.array[:] = saved
                if ratio < lc.max_continuation_ratio:  # a smaller step
                    ratio = retry_ratio(ratio, (delta, eta), (new_delta, new_eta),
                                        (delta_floor, eta_target))
                    self.regularization.value, self.viscosity.value = delta, eta
                    log.info(
                        "continuation to δ=%.3g failed (%d its): ratio %.3g", new_delta, its, ratio
                    )
                    continue
                step_ok, its = self.pseudo_time(
                    lc.pseudo_time_restart, lc.pseudo_time_fallback_steps
                )
                kind = "pseudo-time"
            if self.solver.interrupted:
                # back to the last accepted state: results and fields describe it, not a
                # half-done Newton iterate at a δ that was never reached
                self.w.x.array[:] = saved
                self.regularization.value, self.viscosity.value = delta, eta
                break
            if not step_ok:
                self.w.x.array[:] = saved
                self.regularization.value, self.viscosity.value = delta, eta
                stalled = True
                self.stop_reason = (
                    f"the continuation stalled at δ = {delta:.4g} 1/s, η = {eta:.4g} Pa·s "
                    f"(target δ = {delta_target:g}, η = {eta_target:g})"
                )
                if self.comm.rank == 0:
                    log.warning(self.stop_reason)
                break
            delta, eta = new_delta, new_eta
            self._accept(writer, its, kind)
            ratio = max(lc.continuation_ratio, ratio * ratio)
        if self.solver.interrupted:
            self.interrupted = self.solver.interrupted
            self.stop_reason = interrupt.describe(self.interrupted)
            converged = False
        elif not ok:
            converged = False
            self.stop_reason = "the cold start did not converge (Newton and pseudo-time from rest)"
        else:
            self.steady, self.steady_detail = self.steady_check()
            if stalled:   # short of the target δ: not the steady state asked for, whatever Q did
                self.steady = False
                self.steady_detail = f"{self.stop_reason}; {self.steady_detail}"
            converged = bool(self.steady)
            if self.arrested and self.comm.rank == 0:
                log.warning(self.steady_detail)
            self.stop_reason = self.stop_reason or (
                "steady state reached" if converged else "not steady: " + self.steady_detail
            )
        if writer:
            if not self.step_count:
                # no state converged (a cold start that failed or was stopped): the fields of
                # the last iterate, at t = 0, so that the failure can be looked at; the
                # results stay null (they read the accepted continuation steps only)
                with timers.region("fenicsgran: commit"):
                    self._commit()
            writer.write_fields(self, self.t)
        return self.run_stats(converged, start)
