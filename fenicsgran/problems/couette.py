"""Couette flow of a granular material around a rotating rough cylinder (Hencky-cone seed, §4).

Setting: a rough cylinder of radius r0 turns at ω0 (rad/s) in a medium under the axial pressure
p0 (Pa); the outer radius R_out ≫ r1 is fixed; no weight, no inertia.  Seed steady state (4.3),
(4.4): a flow zone r0 < r < r1 at ρ*, ω = A (r1²/r² − 1), A = ω0 r0²/(r1² − r0²), beyond it a
dead zone, the limit state (3.4) at r1: r1 = r0 √(1 + 2ηω0ν0/p0), p1 = p0 (1 + 2/ν0²),
M0 = 4πηA r1².  Conditions: the ``azimuthal_shear`` column (u_r, rotation ψ, axial potential w)
per unit current height; ψ(r0) = ψ0(t), ω = ω0 (1 − exp(−t/T_r)); ψ(R_out) = 0; traction −p_lat
on both radii; ring ends on a compliant lid, p_z = p0 + K_z max(ε_z, 0).  Signs: tension
positive; p0, p1 compressive; ω, ψ counter-clockwise; σ_rφ < 0.

``results``: ``flow_zone_radius`` r1 (m, from ∫ ω r dr with the profile (4.3)),
``flow_zone_radius_1pct`` (m, where ω falls to 1 % of the wall's), ``dilated_radius`` (m, where
ρ = (ρ* + ρ0)/2), ``torque`` M0 (N per unit current height, positive: the torque the cylinder
applies), ``predicted_flow_zone_radius``, ``predicted_torque``, ``threshold_torque``,
``predicted_flow_zone_pressure`` p1 (the default of p_f and p_lat: an input of the run, not
a prediction it tests), ``nu0`` (:func:`fenicsgran.analytic_hencky.couette_flow`),
``flow_zone_radius_rel_error``, ``torque_rel_error``, ``torque_of_measured_radius`` (N,
4πηA r1² of the measured r1), ``inverse_nu0``, ``inverse_eta`` (Pa·s; (4.4) of the measured M0,
r1), ``flow_zone_pressure`` (Pa, mean −σ_rr over r < 0.8 r1), ``lid_flow_zone_pressure`` p_f and
``lateral_pressure`` p_lat (Pa), ``interface_shear_ratio`` M0/(2π r1² p0) (1/ν0 in the seed),
``wall_angular_velocity`` (rad/s), ``angular_velocity_profile`` (``r`` m, ``omega``,
``omega_predicted`` rad/s), ``density_profile`` (``r`` m, ``density`` kg/m³), ``steady_change``
(relative change of r1 over the last quarter of the run).

Derivation and design notes: docs/couette.md.

``loading.flow_zone_pressure`` is 0 (the seed's p1) or at least p0 (p_f = p0: a uniform end
pressure); a p_f between would give the lid a negative stiffness and is refused.

With ``material.kappa_star`` > 0 the critical state has friction and the seed's flow-zone
closed forms do not apply: the ``predicted_*`` keys are null and ``closed_form_note`` says why;
``nu0`` and ``threshold_torque`` M0* = 2π r0² p0/ν0 (the onset of flow from rest at ρ0) are
still given.  When
the predicted r1 does not fit inside R_out (r1 ≥ ``mesh.outer_radius``) the ``predicted_*``
values are kept but ``flow_zone_radius_rel_error``, ``torque_rel_error`` and
``omega_predicted`` are null, and ``closed_form_note`` says why.  When the measured ω moment
inverts to an r1 beyond the column's current outer radius, ``flow_zone_radius`` and the
quantities computed from it (``flow_zone_radius_rel_error``, ``torque_of_measured_radius``,
``inverse_*``, ``interface_shear_ratio``, ``flow_zone_pressure``) are null and
``flow_zone_radius_note`` says why.
"""
from __future__ import annotations

import logging
import math
from dataclasses import dataclass

import numpy as np
import ufl
from dolfinx import fem, mesh as dmesh
from mpi4py import MPI
from petsc4py import PETSc

from fenicsgran import compat, forms, plotting
from fenicsgran.schema import bounds, require
from fenicsgran.problems.spec import ProblemSpec
from fenicsgran.problems.column import ColumnProblem, SteadyLoading

log = logging.getLogger(__name__)

INNER, OUTER = 1, 2
"""Facet (vertex) tags of the inner cylinder and the outer boundary."""



@dataclass
class CouetteMesh:
    """``[mesh]``: the radial column."""

    inner_radius: float = bounds(0.0, lo_open=True, default=0.1, doc="r0, m")
    outer_radius: float = bounds(0.0, lo_open=True, default=0.5, doc="R_out, m (several r1)")
    cells: int = bounds(2, 100000, default=100)
    degree: int = bounds(1, 3, default=2)
    quadrature_degree: int = bounds(1, 8, default=3)

    def validate(self):
        """Require R_out > r0."""
        require(self.outer_radius > self.inner_radius,
                f"mesh.outer_radius = {self.outer_radius!r} is outside the allowed range "
                f"({self.inner_radius:g}, inf)")


@dataclass
class CouetteLoading(SteadyLoading):
    """``[loading]``: the wall's rotation, the pressures and the time span."""

    angular_velocity: float = bounds(0.0, lo_open=True, default=1.0, doc="ω0, rad/s")
    axial_pressure: float = bounds(0.0, lo_open=True, default=1.0e4, doc="p0, Pa")
    flow_zone_pressure: float = bounds(
        0.0, default=0.0,
        doc="p_f, Pa: the lid's axial pressure on a ring loosened to ρ*, 0 or ≥ p0 "
            "(0: the seed's p1 = p0 (1 + 2/ν0²))")
    lateral_pressure: float = bounds(
        0.0, default=0.0,
        doc="p_lat, Pa: radial traction on both radii (0: the seed's p1)")
    ramp_time: float = bounds(0.0, default=2.0,
                              doc="T_r, s: ω0 (1 − exp(−t/T_r)) (0: ω0 from the start)")
    duration: float = bounds(0.0, lo_open=True, default=16.0, doc="s")
    steps: int = bounds(1, 1000000, default=1600)
    rest_fraction: float = bounds(
        0.0, 1.0, lo_open=True, hi_open=True, default=0.01,
        doc="ω/ω_wall marking the edge of the flow zone (flow_zone_radius_1pct)")

    def validate(self):
        """Require p_f = 0 (the seed's p1) or p_f ≥ p0 (Pa): the lid's stiffness
        K_z = (p_f − p0)/(κ* − 1) is then ≥ 0 (p_f = p0: a uniform end pressure).  A p_f below
        p0 would unload a dilating ring (K_z < 0, a tensile end traction past ε_z = κ* − 1),
        where the seed's flow zone is compressed more (p1 > p0, §4); then the column's
        time-span checks."""
        require(self.flow_zone_pressure == 0.0 or self.flow_zone_pressure >= self.axial_pressure,
                f"loading.flow_zone_pressure = {self.flow_zone_pressure!r} is below "
                f"loading.axial_pressure = {self.axial_pressure!r}: the lid on a dilated ring "
                f"must push at least p0 (p_f ≥ p0), or 0 for the seed's p1")
        super().validate()


def omega_moment(x):
    """I(x) = ∫_{r0}^{r1} ω r dr/(ω0 r0²) of the profile (4.3), x = r1/r0 > 1."""
    x2 = x * x
    return (x2 * math.log(x) - 0.5 * (x2 - 1.0)) / (x2 - 1.0)


def radius_of_moment(moment):
    """Inverse of :func:`omega_moment` (bisection on x ∈ (1, 1e6)); None if I ≤ 0."""
    if not moment > 0:
        return None
    lo, hi = 1.0 + 1e-12, 2.0
    while omega_moment(hi) < moment:
        hi *= 2.0
        if hi > 1e6:
            return None
    for _ in range(200):
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if omega_moment(mid) < moment else (lo, mid)
    return 0.5 * (lo + hi)


class Couette(ColumnProblem):
    """The Couette problem: a radial column with the wall's rotation (see the module docstring)."""

    steady_monitors = ("flow_zone_radius",)

    formulation = "azimuthal_shear"
    displacement_dim = 3

    def __init__(self, cfg, comm, material):
        super().__init__(cfg, comm, material)
        m = cfg.mesh
        self.mesh = dmesh.create_interval(comm, m.cells, [m.inner_radius, m.outer_radius])
        self.degree, self.quadrature_degree = m.degree, m.quadrature_degree
        fdim = self.mesh.topology.dim - 1
        self.mesh.topology.create_connectivity(fdim, self.mesh.topology.dim)
        inner = dmesh.locate_entities_boundary(self.mesh, fdim,
                                               lambda x: np.isclose(x[0], m.inner_radius))
        outer = dmesh.locate_entities_boundary(self.mesh, fdim,
                                               lambda x: np.isclose(x[0], m.outer_radius))
        facets = np.concatenate([inner, outer]).astype(np.int32)
        values = np.concatenate([np.full(inner.size, INNER),
                                 np.full(outer.size, OUTER)]).astype(np.int32)
        order = np.argsort(facets)
        self.facet_tags = dmesh.meshtags(self.mesh, fdim, facets[order], values[order])
        self.ds = ufl.Measure("ds", domain=self.mesh, subdomain_data=self.facet_tags)
        self.wall_angle = fem.Constant(self.mesh, PETSc.ScalarType(0.0))
        # the rings' axial stretch 1 + ε_z at the quadrature points, from the last accepted step:
        # the lid's end traction uses it (the volume weight, kinematics.azimuthal_shear_weight,
        # takes ε_z of the current displacement)
        Q = compat.quadrature_space(self.mesh, m.quadrature_degree)
        self.stretch = fem.Function(Q, name="axial_stretch")
        self.stretch.x.array[:] = 1.0
        self._stretch_dofs = compat.cell_dofs(Q).ravel()
        self._qpoints = compat.quadrature_points(self.mesh, m.quadrature_degree)
        self.dxq = ufl.Measure("dx", domain=self.mesh,
                               metadata={"quadrature_degree": m.quadrature_degree,
                                         "quadrature_scheme": "default"})

    # --- parameters -------------------------------------------------------
    def _nu0(self):
        """ν0 of the seed's limit state (3.4): 1/τ:σ of the model's simple shear at rest."""
        return 1.0 / self.material.simple_shear_limit_ratio()

    def seed_pressure(self):
        """p1 = p0 (1 + 2/ν0²) of the seed (Pa), ν0 from the material's ϰ0."""
        nu0 = self._nu0()
        return (self.cfg.loading.axial_pressure * (1.0 + 2.0 / nu0**2) if nu0
                else self.cfg.loading.axial_pressure)

    def flow_zone_pressure(self):
        """p_f (Pa): the lid's axial pressure on a ring loosened to ρ* (default: the seed's p1)."""
        ld = self.cfg.loading
        return ld.flow_zone_pressure or self.seed_pressure()

    def lateral_pressure(self):
        """p_lat (Pa): the radial traction on both radii (default: the seed's p1)."""
        ld = self.cfg.loading
        return ld.lateral_pressure or self.seed_pressure()

    def lid_stiffness(self):
        """K_z = (p_f − p0)/(κ* − 1), Pa (0 without ρ*)."""
        rho0, rho_star = self.material.reference_density, self.material.critical_density
        if not (rho0 and rho_star):
            return 0.0
        return ((self.flow_zone_pressure() - self.cfg.loading.axial_pressure)
                / (rho0 / rho_star - 1.0))

    # --- physics ----------------------------------------------------------
    def dirichlet(self, V):
        """w(r0) = 0, ψ(r0) = ψ0(t) (the rough wall), ψ(R_out) = 0; records the wall's dofs."""
        fdim = self.mesh.topology.dim - 1
        inner = fem.locate_dofs_topological(V.sub(1), fdim, self.facet_tags.find(INNER))
        outer = fem.locate_dofs_topological(V.sub(1), fdim, self.facet_tags.find(OUTER))
        self._wall_dofs = inner
        w0 = fem.locate_dofs_topological(V.sub(2), fdim, self.facet_tags.find(INNER))
        zero = fem.Constant(self.mesh, PETSc.ScalarType(0.0))
        return [fem.dirichletbc(zero, w0, V.sub(2)),            # the axial potential's constant
                fem.dirichletbc(self.wall_angle, inner, V.sub(1)),
                fem.dirichletbc(fem.Constant(self.mesh, PETSc.ScalarType(0.0)), outer, V.sub(1))]

    def external_work(self, v):
        """Per unit current height: radial traction −p_lat on both radii, axial end traction −p_z.

        With the weight 2πR/(1 + ε_z) of the formulation, P_rR 2πR/(1 + ε_z) = σ_rr 2πr, so the
        radial traction per unit current height is −p_lat 2πr ≈ −p_lat 2πR (u_r/R is
        elastic-scale); the axial end traction enters the ε_z equation with the same weight as
        the stress, giving J_p σ_zz = −p_z per ring (J_p = F_rr F_φφ, the in-plane area ratio,
        ≈ 1), with p_z = p0 + K_z max(ε_z, 0) from ε_z of the last accepted step.
        """
        ld = self.cfg.loading
        R = ufl.SpatialCoordinate(self.mesh)[0]
        eps_z = self.stretch - 1.0
        p_z = ld.axial_pressure + self.lid_stiffness() * ufl.max_value(eps_z, 0.0)
        p_lat = self.lateral_pressure()
        return (-p_z * v[2].dx(0) * 2 * math.pi * R / self.stretch * self.dxq
                + p_lat * v[0] * 2 * math.pi * R * self.ds(INNER)      # outward normal −e_r at r0
                - p_lat * v[0] * 2 * math.pi * R * self.ds(OUTER))

    def wall_angular_velocity(self, t):
        """ω of the wall (rad/s): ω0 (1 − exp(−t/T_r))."""
        ld = self.cfg.loading
        return ld.angular_velocity * (-math.expm1(-t / ld.ramp_time) if ld.ramp_time > 0 else 1.0)

    def wall_rotation(self, t):
        """ψ0 (rad) = ∫ ω dt = ω0 (t − T_r (1 − exp(−t/T_r)))."""
        ld = self.cfg.loading
        tr, w0 = ld.ramp_time, ld.angular_velocity
        return w0 * t if tr == 0 else w0 * (t + tr * math.expm1(-t / tr))

    def set_load(self, t):
        """Set the wall's rotation ψ0(t) (rad)."""
        self.wall_angle.value = self.wall_rotation(t)

    # --- predictions ------------------------------------------------------
    def predictions(self, sim):
        """The seed's (4.3), (4.4) for the model's ϰ0 and η: r1 (m), M0 and M0* (N), p1 (Pa), ν0.

        Evaluated before the run (``sim`` is not used).  ``nu0`` and ``threshold_torque``
        M0* = 2π r0² p0/ν0 (the onset of flow from rest, the limit state (3.4) at ρ0 on the
        cylinder) are always given: they do not depend on the critical state.  A
        ``closed_form_note`` when the flow-zone forms do not apply: the critical state has
        friction (the other ``predicted_*`` null), or the predicted r1 does not fit inside R_out
        (:meth:`prediction_fits`; the predictions kept, the run not compared with them).
        """
        from fenicsgran import analytic_hencky as ah
        mat, m, ld = self.material, self.cfg.mesh, self.cfg.loading
        eta, k0 = mat.shear_viscosity, mat.cone_at_rest()[0]
        if not (eta and k0 and mat.newtonian_critical_state):
            nu0 = self._nu0()
            note = {"closed_form_note": mat.closed_form_note()} if eta and k0 else {}
            return {"predicted_flow_zone_radius": None, "predicted_torque": None,
                    "predicted_flow_zone_pressure": None, "nu0": nu0,
                    "threshold_torque": 2.0 * math.pi * m.inner_radius**2 * ld.axial_pressure / nu0,
                    **note}
        c = ah.couette_flow(m.inner_radius, ld.angular_velocity, eta, ld.axial_pressure, k0)
        out = {"predicted_flow_zone_radius": float(c["r1"]), "predicted_torque": float(c["M0"]),
               "predicted_flow_zone_pressure": float(c["p1"]),
               "threshold_torque": float(c["M0_star"]),
               "nu0": float(c["nu0"])}
        if not self.prediction_fits(out["predicted_flow_zone_radius"]):
            out["closed_form_note"] = (
                f"the seed's (4.3)-(4.4) are for an unbounded medium; the predicted flow zone "
                f"r1 = {c['r1']:.4g} m does not fit inside the outer radius mesh.outer_radius = "
                f"{m.outer_radius:g} m (fixed, ψ = 0), so the run is not compared with them "
                f"(no relative errors, no predicted profile)")
        return out

    def prediction_fits(self, r1_predicted) -> bool:
        """True when the predicted flow zone r0 < r < r1 (m) lies inside the column, r1 < R_out:
        the seed's (4.3)–(4.4) are for an unbounded medium, the column ends at R_out."""
        return r1_predicted is not None and r1_predicted < self.cfg.mesh.outer_radius

    # --- observables ------------------------------------------------------
    def start(self, sim):
        """Compile the ω-moment and wall-torque forms and evaluate the predictions."""
        V = sim.V
        self._maps = [V.sub(i).collapse()[1] for i in range(3)]
        V0 = V.sub(0).collapse()[0]
        self._owned = V0.dofmap.index_map.size_local
        self._R_nodes = V0.tabulate_dof_coordinates()[: self._owned, 0]
        self._v = fem.Function(V)
        u = sim.u
        R = ufl.SpatialCoordinate(self.mesh)[0]
        r = R + u[0]
        # ∫ ω r dr over the current column (dr = (1 + u_r') dR)
        self._moment_form = fem.form(self._v[1] * r * (1 + u[0].dx(0)) * sim.dx)
        # torque of the wall: virtual work of a unit rotation of the inner node, committed stress
        self._w = fem.Function(V)
        self._w.x.array[self._wall_dofs] = 1.0
        self._torque_form = fem.form(
            forms.internal_virtual_work(sim, sim.qp.functions["stress"], self._w)
            - self.external_work(self._w))
        self._r_q = fem.Expression(r, sim.qp.points)
        self._stretch_expr = fem.Expression(1 + u[2].dx(0), self._qpoints)
        self._cells = sim.qp.cells
        self._pred = self.predictions(sim)

    def _sum(self, form):
        return self.comm.allreduce(fem.assemble_scalar(form), op=MPI.SUM)

    def _profile(self, sim):
        """Current node radii (ascending) and ω there (all ranks)."""
        v = self._velocity(sim)
        r = self._R_nodes + sim.u.x.array[self._maps[0]][: self._owned]
        omega = v[self._maps[1]][: self._owned]
        return self._gather_sorted(r, omega)

    def _radius(self, r, omega):
        """(r1 from the ω moment, the 1 % radius) of the current profile (collective)."""
        moment = self._sum(self._moment_form)
        w_wall, r0 = float(omega[0]), float(r[0])
        if w_wall <= 0.0:
            return None, None
        x = radius_of_moment(moment / (w_wall * r0**2))
        return (x * r0 if x else None,
                self._crossing(r, omega, self.cfg.loading.rest_fraction * w_wall, rising=False))

    def observe(self, sim):
        """History row: wall ω (rad/s), r1 and 1 % radius (m), torque (N); updates the stretch."""
        r, omega = self._profile(sim)
        r1, r1pct = self._radius(r, omega)
        torque = self._sum(self._torque_form)
        # the lid follows ε_z, one step behind
        values = compat.eval_expression(self._stretch_expr, self.mesh, self._cells)
        self.stretch.x.array[self._stretch_dofs] = values.ravel()
        nan = float("nan")
        return self.track_steady(sim.t, {
            "wall_angular_velocity": float(omega[0]),
            "flow_zone_radius": r1 if r1 is not None else nan,
            "flow_zone_radius_1pct": r1pct if r1pct is not None else nan, "torque": torque})

    def progress(self, row):
        """Log text: wall ω, r1 (and the 1 % radius), torque."""
        return (f"wall ω {row['wall_angular_velocity']:.4g} rad/s"
                f"  r1 {row['flow_zone_radius']:.4f} m"
                f" (1% {row['flow_zone_radius_1pct']:.4f} m)  torque {row['torque']:.4g} N")

    # --- results ----------------------------------------------------------
    def results(self, sim) -> dict:
        """The summary's ``results`` (keys in the module docstring); warns if r1 is not steady."""
        ld, m = self.cfg.loading, self.cfg.mesh
        r, omega = self._profile(sim)
        r1, r1pct = self._radius(r, omega)
        torque = self._sum(self._torque_form)
        out = dict(self._pred)
        r_out = float(r[-1])        # the column's current outer radius
        if r1 is not None and r1 > r_out:
            # the inversion assumes the profile (4.3) inside a dead zone; a moment that needs
            # an r1 outside the column is no such profile: no radius, nothing computed from it
            out["flow_zone_radius_note"] = (
                f"the ω moment inverts to r1 = {r1:.4g} m, beyond the column's outer radius "
                f"{r_out:.4g} m: the angular velocity profile is not the seed's flow zone (4.3) "
                f"inside a dead zone, so flow_zone_radius and the quantities computed from it "
                f"are null")
            if self.comm.rank == 0:
                log.warning("%s", out["flow_zone_radius_note"])
            r1 = None
        r_q = compat.eval_expression(self._r_q, self.mesh,
                                     sim.qp.cells[: sim.qp.n_owned]).ravel()
        rho = sim.qp.owned("density").ravel()
        s_rr = sim.qp.owned("stress")[:, 0, 0]
        r_q, rho, s_rr = self._gather_sorted(r_q, rho, s_rr)
        rho_star = self.material.critical_density
        dilated = (self._crossing(r_q, rho, 0.5 * (rho_star + self.material.reference_density),
                                  rising=True)
                   if rho_star else None)
        p_flow = float(-s_rr[r_q < 0.8 * r1].mean()) if r1 and (r_q < 0.8 * r1).any() else None
        eta = self.material.shear_viscosity
        w_wall = float(omega[0])
        torque_r1 = None
        inverse = (None, None)
        if r1 and eta:
            from fenicsgran import analytic_hencky as ah
            A = w_wall * m.inner_radius**2 / (r1**2 - m.inner_radius**2)
            torque_r1 = 4 * math.pi * eta * A * r1**2
            inverse = tuple(float(x) for x in ah.couette_inverse(torque, m.inner_radius, r1,
                                                                 w_wall, ld.axial_pressure))
        r1p, m0p = out["predicted_flow_zone_radius"], out["predicted_torque"]
        if not self.prediction_fits(r1p):
            # the seed's flow zone does not fit in the column: nothing to compare with
            r1p = m0p = None
        om_pred = None
        if r1p:
            A = ld.angular_velocity * m.inner_radius**2 / (r1p**2 - m.inner_radius**2)
            om_pred = np.where(r <= r1p, A * (r1p**2 / r**2 - 1.0), 0.0).tolist()
        out.update({
            "flow_zone_radius": r1,
            "flow_zone_radius_1pct": r1pct,
            "dilated_radius": dilated,
            "flow_zone_radius_rel_error": (r1 / r1p - 1.0) if (r1 and r1p) else None,
            "torque": torque,
            "torque_rel_error": (torque / m0p - 1.0) if m0p else None,
            "torque_of_measured_radius": torque_r1,
            "inverse_nu0": inverse[0],
            "inverse_eta": inverse[1],
            "interface_shear_ratio": (torque / (2 * math.pi * r1**2 * ld.axial_pressure)
                                      if r1 else None),
            "flow_zone_pressure": p_flow,
            "lid_flow_zone_pressure": self.flow_zone_pressure(),
            "lateral_pressure": self.lateral_pressure(),
            "wall_angular_velocity": w_wall,
            "angular_velocity_profile": {"r": r.tolist(), "omega": omega.tolist(),
                                         "omega_predicted": om_pred},
            "density_profile": {"r": r_q.tolist(), "density": rho.tolist()},
        })
        out.update(self.steady_results("the flow zone"))
        return out

    def plots(self, writer, results):
        """``angular_velocity_profile.png``: ω(r) against (4.3) and the density profile."""
        if self.comm.rank != 0:
            return
        plt = plotting.pyplot()
        ld, m = self.cfg.loading, self.cfg.mesh
        prof, dens = results["angular_velocity_profile"], results["density_profile"]
        r, om = np.array(prof["r"]), np.array(prof["omega"])
        r1, r1p = results["flow_zone_radius"], results.get("predicted_flow_zone_radius")
        if not self.prediction_fits(r1p):
            r1p = None      # no (4.3) beyond the column (``closed_form_note``)
        fig, (ax, bx) = plt.subplots(1, 2, figsize=(8.0, 4.0), sharex=True)
        ax.plot(r, om, "o", ms=3, label="FE")
        if r1p:
            rr = np.linspace(m.inner_radius, r.max(), 300)
            A = ld.angular_velocity * m.inner_radius**2 / (r1p**2 - m.inner_radius**2)
            ax.plot(rr, np.where(rr <= r1p, A * (r1p**2 / rr**2 - 1), 0.0), "-",
                    label=f"(4.3), r1 = {r1p:.4f} m")
        if r1:
            ax.axvline(r1, color="k", lw=0.6, ls="--", label=f"measured r1 = {r1:.4f} m")
        ax.set_xlabel("r (m)")
        ax.set_ylabel("ω (rad/s)")
        ax.set_xlim(m.inner_radius,
                    min(r.max(), 2.0 * max(r1 or 0.0, r1p or 0.0, m.inner_radius)))
        ax.legend(fontsize=8)
        bx.plot(dens["r"], dens["density"], ".", ms=3)
        bx.set_xlabel("r (m)")
        bx.set_ylabel("density ρ (kg/m³)")
        fig.suptitle(f"Couette: ω0 = {ld.angular_velocity:g} rad/s, p0 = {ld.axial_pressure:g} Pa")
        plotting.save(fig, writer, "angular_velocity_profile.png", dpi=120)


SPEC = ProblemSpec(
    name="couette", problem=Couette,
    description="Couette flow around a rotating rough cylinder (radial column, finite rotation)",
    mesh_config=CouetteMesh, loading_config=CouetteLoading,
    models=("hencky_cone",), default_model="hencky_cone",
    material_defaults={"hencky_cone": {"k": 1.0e9, "mu": 1.0e9}})
