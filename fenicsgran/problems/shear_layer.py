"""Deep granular layer sheared by a heavy rough plate (Hencky-cone seed, §6).

Setting (seed §6, Fig. 7): a granular half-space under a rough plate pressing with p0 (Pa) and
moving along x1 at v0 (m/s); gravity g along −x2; slow motion, no inertia.  Seed steady state: a
layer of depth a at ρ* flows with v1 = v0 (1 − d/a), q0 = η v0/a, over a dead zone, with the
limit state (6.1) at its foot, p1 = p0 + ρ* g a, q0 = p1/ν0, whence (6.2)
a = (√(p0² + 4 η ρ* g ν0 v0) − p0)/(2 ρ* g), ν0 = √(1/ϰ0² − 4/3).  Conditions: the ``layer``
column (interval mesh in ξ2 ∈ [−D, 0], unknowns u1, u2), total Lagrangian; bottom fixed (u = 0);
plate rough, u1 = U(t) with the speed v0 (1 − exp(−t/T_r)), normal traction −p0; gravity
−ρ0 g e2.  Signs: tension positive; p0, p1 compressive; q0 > 0 the x1 traction of the plate.

``results``: ``layer_thickness`` a (m, 2 ∫ v1 dx2/v_plate), ``predicted_layer_thickness`` ((6.2),
m), ``predicted_layer_thickness_weightless`` (√(η ν0 v0/(ρ* g)), m), ``layer_thickness_rel_error``
(a/a(6.2) − 1), ``layer_thickness_1pct`` (m, v1 at 1 % of the plate's), ``dilated_thickness``
(m, ρ = (ρ* + ρ0)/2), ``shear_stress`` (Pa, the plate's x1 traction, from the reaction),
``predicted_shear_stress`` (q0 = η v0/a, Pa), ``onset_shear_stress`` (p0/ν0, Pa),
``interface_pressure`` p1 (Pa, −σ22 at depth a), ``interface_stress_ratio`` q0/p1 (1/ν0 in the
seed; ``nu0`` is given), ``plate_velocity`` (m/s), ``plate_pressure``,
``plate_speed`` (the inputs), ``velocity_profile`` (``depth``, ``v1``, ``v1_predicted``: m,
m/s), ``density_profile`` (``depth``, ``density``: m, kg/m³), ``steady_change`` (relative change
of a over the last quarter; a warning above ``loading.steady_tolerance``, 0.5 %).  History:
``plate_speed``, ``layer_thickness``,
``layer_thickness_1pct``, ``shear_stress``.

Derivation and design notes: docs/shear_layer.md.

With ``material.kappa_star`` > 0 the critical state has friction and the seed's closed
form does not apply: the ``predicted_*`` keys are null and ``closed_form_note`` says why.  When
the predicted layer does not fit in the column (its reference thickness a ρ*/ρ0 ≥ ``mesh.depth``)
the ``predicted_*`` values are kept but ``layer_thickness_rel_error`` and ``v1_predicted`` are
null, and ``closed_form_note`` says why.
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
from fenicsgran.schema import bounds
from fenicsgran.problems.spec import ProblemSpec
from fenicsgran.problems.column import ColumnProblem, SteadyLoading

log = logging.getLogger(__name__)

PLATE = 1
"""Facet (vertex) tag of the plate, ξ2 = 0."""



@dataclass
class ShearLayerMesh:
    """``[mesh]``: the column under the plate."""

    depth: float = bounds(0.0, lo_open=True, default=3.0,
                          doc="reference depth D of the column, m")
    cells: int = bounds(2, 100000, default=60, doc="cells over the depth")
    degree: int = bounds(1, 3, default=2)
    quadrature_degree: int = bounds(1, 8, default=3)


@dataclass
class ShearLayerLoading(SteadyLoading):
    """``[loading]``: the plate's pressure and speed, gravity and the time span."""

    plate_pressure: float = bounds(0.0, default=1.0e4, doc="p0, Pa (compression positive)")
    plate_speed: float = bounds(0.0, lo_open=True, default=1.0, doc="v0, m/s")
    ramp_time: float = bounds(0.0, default=2.0,
                              doc="T_r, s: plate speed v0 (1 − exp(−t/T_r)) (0: v0 from the start)")
    gravity: float = bounds(0.0, lo_open=True, default=9.81, doc="g, m/s²")
    duration: float = bounds(0.0, lo_open=True, default=12.0, doc="s")
    steps: int = bounds(1, 1000000, default=1200)
    rest_fraction: float = bounds(
        0.0, 1.0, lo_open=True, hi_open=True, default=0.01,
        doc="v1/v_plate marking the foot of the flowing layer (layer_thickness_1pct)")


class ShearLayer(ColumnProblem):
    """The plate-shear problem: a vertical column under the plate (see the module docstring)."""

    steady_monitors = ("layer_thickness",)

    formulation = "layer"
    displacement_dim = 2

    def __init__(self, cfg, comm, material):
        super().__init__(cfg, comm, material)
        m = cfg.mesh
        self.mesh = dmesh.create_interval(comm, m.cells, [-m.depth, 0.0])
        self.degree, self.quadrature_degree = m.degree, m.quadrature_degree
        fdim = self.mesh.topology.dim - 1
        self.mesh.topology.create_connectivity(fdim, self.mesh.topology.dim)
        top = np.sort(dmesh.locate_entities_boundary(self.mesh, fdim,
                                                     lambda x: np.isclose(x[0], 0.0)))
        top = top.astype(np.int32)
        self.facet_tags = dmesh.meshtags(self.mesh, fdim, top,
                                         np.full(top.size, PLATE, dtype=np.int32))
        self.ds = ufl.Measure("ds", domain=self.mesh, subdomain_data=self.facet_tags)
        self.plate_u1 = fem.Constant(self.mesh, PETSc.ScalarType(0.0))

    # --- physics ----------------------------------------------------------
    def dirichlet(self, V):
        """u = 0 at the bottom ξ2 = −D; u1 = U(t) on the plate (records the plate's dofs)."""
        fdim = self.mesh.topology.dim - 1
        bottom = dmesh.locate_entities_boundary(self.mesh, fdim,
                                                lambda x: np.isclose(x[0], -self.cfg.mesh.depth))
        dofs = fem.locate_dofs_topological(V, fdim, bottom)
        plate = fem.locate_dofs_topological(V.sub(0), fdim, self.facet_tags.find(PLATE))
        self._plate_dofs = plate
        return [fem.dirichletbc(fem.Function(V), dofs),
                fem.dirichletbc(self.plate_u1, plate, V.sub(0))]

    def external_work(self, v):
        """Gravity −ρ0 g e2 per reference volume; the plate's pressure −p0 e2 on the top vertex."""
        ld = self.cfg.loading
        return (-self._density0() * ld.gravity * v[1] * ufl.dx(domain=self.mesh)
                - ld.plate_pressure * v[1] * self.ds(PLATE))

    def plate_speed(self, t):
        """v of the plate (m/s): v0 (1 − exp(−t/T_r)) (v0 from the start for T_r = 0)."""
        ld = self.cfg.loading
        return ld.plate_speed * (-math.expm1(-t / ld.ramp_time) if ld.ramp_time > 0 else 1.0)

    def plate_displacement(self, t):
        """u1 of the plate (m): ∫ v dt = v0 (t − T_r (1 − exp(−t/T_r)))."""
        ld = self.cfg.loading
        tr, v0 = ld.ramp_time, ld.plate_speed
        if tr == 0:
            return v0 * t
        return v0 * (t + tr * math.expm1(-t / tr))

    def set_load(self, t):
        """Set the plate's displacement U(t) (m)."""
        self.plate_u1.value = self.plate_displacement(t)

    # --- predictions ------------------------------------------------------
    def predictions(self, sim):
        """(6.2), its weightless limit, q0 = η v0/a, the onset stress p0/ν0 (None without η, ρ*).

        Evaluated before the run (``sim`` is not used).  A ``closed_form_note`` when (6.2) does
        not apply: the critical state has friction (the ``predicted_*`` null), or the predicted
        layer does not fit in the column (:meth:`prediction_fits`; the predictions kept, the run
        not compared with them).
        """
        from fenicsgran import analytic_hencky as ah
        mat, ld = self.material, self.cfg.loading
        eta, rho_star = mat.shear_viscosity, mat.critical_density
        nu0 = 1.0 / mat.simple_shear_limit_ratio()
        out = {"nu0": nu0, "onset_shear_stress": ld.plate_pressure / nu0}
        if not (eta and rho_star and mat.newtonian_critical_state):
            note = {"closed_form_note": mat.closed_form_note()} if eta and rho_star else {}
            return dict(out, predicted_layer_thickness=None,
                        predicted_layer_thickness_weightless=None,
                        predicted_shear_stress=None, **note)
        a = float(ah.plate_layer_thickness(ld.plate_pressure, eta, rho_star, ld.gravity, nu0,
                                           ld.plate_speed))
        out = dict(out, predicted_layer_thickness=a,
                   predicted_layer_thickness_weightless=float(ah.plate_layer_thickness_weightless(
                       eta, rho_star, ld.gravity, nu0, ld.plate_speed)),
                   predicted_shear_stress=float(ah.plate_shear_stress(eta, ld.plate_speed, a)))
        if not self.prediction_fits(a):
            D = self.cfg.mesh.depth
            out["closed_form_note"] = (
                f"the seed's (6.2) is for a half-space; the predicted layer a = {a:.4g} m at ρ* "
                f"takes {a * rho_star / self._density0():.4g} m of reference depth (a ρ*/ρ0), "
                f"not less than the column's mesh.depth = {D:g} m, so no dead zone is left "
                f"above the fixed bottom and the run is not compared with (6.2) (no relative "
                f"error, no predicted profile)")
        return out

    def prediction_fits(self, a_predicted) -> bool:
        """True when the predicted layer leaves a dead zone in the column: its reference thickness
        a ρ*/ρ0 (m; the layer of current thickness a is loosened from ρ0 to ρ*, the column
        stretching along x2 only) is below the column's reference depth D.  (6.2) is for a
        half-space; the column ends at the fixed bottom ξ2 = −D."""
        rho_star = self.material.critical_density
        return (a_predicted is not None and rho_star is not None
                and a_predicted * rho_star / self._density0() < self.cfg.mesh.depth)

    # --- observables ------------------------------------------------------
    def start(self, sim):
        """Compile the flux and plate-reaction forms and evaluate the predictions."""
        V1, self._map1 = sim.V.sub(0).collapse()
        _, self._map2 = sim.V.sub(1).collapse()
        n_owned = V1.dofmap.index_map.size_local
        self._owned = n_owned
        self._xi_nodes = V1.tabulate_dof_coordinates()[:n_owned, 0]
        self._v = fem.Function(sim.V)
        u = sim.u
        stretch = 1 + u[1].dx(0)
        # ∫ v1 dx2 over the current column (dx2 = κ dξ2)
        self._flux_form = fem.form(self._v[0] * stretch * sim.dx)
        # the plate's x1 traction: virtual work of a unit x1 displacement of the plate, with the
        # committed Cauchy stress (the rate form of the stress sees u_prev = u once a step is
        # accepted, so its viscous part would vanish here)
        self._w = fem.Function(sim.V)
        self._w.x.array[self._plate_dofs] = 1.0
        self._reaction_form = fem.form(
            forms.internal_virtual_work(sim, sim.qp.functions["stress"], self._w)
            - self.external_work(self._w))
        self._x2_q = fem.Expression(ufl.SpatialCoordinate(self.mesh)[0] + u[1], sim.qp.points)
        self._pred = self.predictions(sim)

    def _sum(self, form):
        return self.comm.allreduce(fem.assemble_scalar(form), op=MPI.SUM)

    def _plate_height(self, sim):
        """Current height x2 of the plate (ξ2 = 0), on all ranks."""
        u2 = sim.u.x.array[self._map2][: self._owned]
        top = np.isclose(self._xi_nodes, 0.0)
        return self.comm.allreduce(float(u2[top].max()) if top.any() else -np.inf, op=MPI.MAX)

    def _profile(self, sim):
        """Node depths below the plate (ascending) and v1 there (all ranks)."""
        v = self._velocity(sim)
        x2 = self._xi_nodes + sim.u.x.array[self._map2][: self._owned]
        depth = self._plate_height(sim) - x2
        v1 = v[self._map1][: self._owned]
        return self._gather_sorted(depth, v1)

    def _thickness(self, depth, v1):
        """(a, a_1%) of the current profile, relative to the plate's speed v1[0] (collective)."""
        flux = self._sum(self._flux_form)
        v_plate = float(v1[0])
        if v_plate <= 0.0:
            return 0.0, None
        return (2.0 * flux / v_plate,
                self._crossing(depth, v1, self.cfg.loading.rest_fraction * v_plate, rising=False))

    def _stress_profile(self, sim):
        """Quadrature-point depths (ascending), density and σ22 (all ranks)."""
        x2 = compat.eval_expression(self._x2_q, self.mesh,
                                    sim.qp.cells[: sim.qp.n_owned]).ravel()
        depth = self._plate_height(sim) - x2
        rho = sim.qp.owned("density").ravel()
        s22 = sim.qp.owned("stress")[:, 1, 1]
        return self._gather_sorted(depth, rho, s22)

    def observe(self, sim):
        """History row: plate speed (m/s), a and a_1% (m), plate traction (Pa)."""
        depth, v1 = self._profile(sim)
        a, a_foot = self._thickness(depth, v1)
        q = self._sum(self._reaction_form)
        return self.track_steady(sim.t, {
            "plate_speed": float(v1[0]), "layer_thickness": a,
            "layer_thickness_1pct": a_foot if a_foot is not None else float("nan"),
            "shear_stress": q})

    def progress(self, row):
        """Log text: plate speed, a (and a_1%), plate traction in kPa."""
        return (f"plate {row['plate_speed']:.4g} m/s  layer {row['layer_thickness']:.4f} m"
                f" (1% foot {row['layer_thickness_1pct']:.4f} m)"
                f"  traction {row['shear_stress'] / 1e3:.4g} kPa")

    # --- results ----------------------------------------------------------
    def results(self, sim) -> dict:
        """The summary's ``results`` (keys in the module docstring); warns if a is not steady."""
        ld = self.cfg.loading
        depth, v1 = self._profile(sim)
        a, a_foot = self._thickness(depth, v1)
        q = self._sum(self._reaction_form)
        out = dict(self._pred)
        a_pred = out["predicted_layer_thickness"]
        if not self.prediction_fits(a_pred):
            a_pred = None       # the seed's layer does not fit in the column: nothing to compare
        d_q, rho_q, s22_q = self._stress_profile(sim)
        rho_star = self.material.critical_density
        dilated = (self._crossing(d_q, rho_q, 0.5 * (rho_star + self._density0()), rising=True)
                   if rho_star else None)
        p1 = float(np.interp(a, d_q, -s22_q)) if a > 0 else None
        v_pred = ((ld.plate_speed * np.clip(1 - depth / a_pred, 0.0, None)).tolist()
                  if a_pred else None)
        out.update({
            "layer_thickness": a,
            "layer_thickness_1pct": a_foot,
            "dilated_thickness": dilated,
            "layer_thickness_rel_error": (a / a_pred - 1.0) if a_pred else None,
            "shear_stress": q,
            "interface_pressure": p1,
            "interface_stress_ratio": q / p1 if p1 else None,
            "plate_velocity": float(v1[0]),
            "plate_pressure": ld.plate_pressure,
            "plate_speed": ld.plate_speed,
            "velocity_profile": {"depth": depth.tolist(), "v1": v1.tolist(),
                                 "v1_predicted": v_pred},
            "density_profile": {"depth": d_q.tolist(), "density": rho_q.tolist()},
        })
        out.update(self.steady_results("the flowing layer"))
        return out

    def plots(self, writer, results):
        """``velocity_profile.png``: v1 against depth with (6.2), and the density profile."""
        if self.comm.rank != 0:
            return
        plt = plotting.pyplot()
        ld = self.cfg.loading
        prof, dens = results["velocity_profile"], results["density_profile"]
        depth, v1 = np.array(prof["depth"]), np.array(prof["v1"])
        a, a_pred = results["layer_thickness"], results.get("predicted_layer_thickness")
        if not self.prediction_fits(a_pred):
            a_pred = None       # no (6.2) beyond the column (``closed_form_note``)
        d_max = min(depth.max(), 2.5 * max(a, a_pred or 0.0))
        fig, (ax, bx) = plt.subplots(1, 2, figsize=(8.0, 4.0), sharey=True)
        ax.plot(v1, -depth, "o", ms=3, label="FE")
        if a_pred:
            d = np.linspace(0.0, d_max, 200)
            ax.plot(ld.plate_speed * np.clip(1 - d / a_pred, 0, None), -d, "-",
                    label=f"steady (6.2), a = {a_pred:.3f} m")
        ax.axhline(-a, color="k", lw=0.6, ls="--", label=f"measured a = {a:.3f} m")
        ax.set_xlabel("v1 (m/s)")
        ax.set_ylabel("x2 − x2(plate) (m)")
        ax.set_ylim(-d_max, 0.02 * d_max)
        ax.legend(fontsize=8)
        bx.plot(dens["density"], -np.array(dens["depth"]), ".", ms=3)
        rho_star = self.material.critical_density
        if rho_star:
            bx.axvline(rho_star, color="k", lw=0.6, ls=":", label="ρ*")
            bx.legend(fontsize=8)
        bx.set_xlabel("density ρ (kg/m³)")
        fig.suptitle(f"plate p0 = {ld.plate_pressure:g} Pa, v0 = {ld.plate_speed:g} m/s")
        plotting.save(fig, writer, "velocity_profile.png", dpi=120)


SPEC = ProblemSpec(
    name="shear_layer", problem=ShearLayer,
    description="deep granular layer under a heavy rough moving plate (1D column, finite strain)",
    mesh_config=ShearLayerMesh, loading_config=ShearLayerLoading,
    models=("hencky_cone",), default_model="hencky_cone",
    material_defaults={"hencky_cone": {"k": 1.0e9, "mu": 1.0e9}})
