"""Deep granular layer sheared by a heavy rough plate (Hencky-cone seed, §6).

Setting (seed §6, Fig. 7): a granular half-space under a rough plate that
presses on it with the pressure p0 (Pa, the plate's weight per unit area) and
moves along x1 at the speed v0 (m/s); gravity g acts along −x2.  In the steady
state a layer of finite depth a under the plate has dilated to the critical
density ρ* (friction ϰ = 0, σᶜ spherical) and flows with the linear profile
v1 = v0 (1 − d/a) (d the depth below the plate), so that the plate's shear
stress is q0 = η v0/a, constant with depth; below it the medium is a dead zone
at rest, and at its top the limit state (6.1) holds with p0 replaced by
p1 = p0 + ρ* g a, q0 = p1/ν0, whence

    p0 a + ρ* g a² = η ν0 v0,   a = (√(p0² + 4 η ρ* g ν0 v0) − p0)/(2 ρ* g)    (6.2)

(the printed "η v0 v0" is η ν0 v0), ν0 = √(1/ϰ0² − 4/3); the weightless plate
p0 → 0 gives a = √(η ν0 v0/(ρ* g)).  Signs: tension positive; p0, p1 are
compressive pressures; q0 > 0 is the x1 traction of the plate on the layer.

Formulation: the ``layer`` column of :mod:`fenicsgran.kinematics` (as in
:mod:`~fenicsgran.problems.inclined_plane`): an interval mesh in the reference
height ξ2 ∈ [−D, 0] (D = ``mesh.depth``, a few times a), plate at ξ2 = 0,
unknowns u1 (along the motion) and u2 (vertical) of ξ2 only, total Lagrangian,
F = [[1, ∂u1/∂ξ2, 0], [0, 1 + ∂u2/∂ξ2, 0], [0, 0, 1]].  The layer is unbounded
along x1 and every section is the same, which is what the seed's solution
assumes.  Bottom ξ2 = −D rough and fixed (u = 0); the plate ξ2 = 0 rough,
u1 = U(t) (Dirichlet) and the normal traction −p0 on u2 (a point load on the
column's top vertex: ``ds`` over the interval's boundary facets, which are
vertices).  Gravity −ρ0 g e2 per unit reference volume.  The medium starts
stress free at rest; the weight and p0 act from t = 0 (carried after the first
viscous instants, η/k ~ 1e-5 s).  Slow motion (no inertia), as in the seed.

Driving (``loading.ramp_time`` T_r): the plate's speed approaches v0 as
v = v0 (1 − exp(−t/T_r)), U = v0 (t − T_r (1 − exp(−t/T_r))).  Why: a point of
the dead zone that once passes its peak shear stress dilates to ρ* and never
recompacts (the loosened medium flows at any shear stress), so the flowing
layer is the deepest layer the transient ever overstressed.  Started at v0 at
once (T_r = 0), the thin young layer's viscous stress η v0/a is far above
p/ν0 and the layer ends 66 % thicker than (6.2) (defaults; q0/p1 = 0.28 at its
foot instead of 1/ν0 = 0.61).  Linear ramps to v0 over 5–40 s left 0–8 %,
erratically: the dilation of a just-failed point takes ~a/v0, during which the
stress keeps rising, and the layer grows in bursts of 2–6 % of a.  With the
exponential approach the rate of increase dies out as v → v0 and the layer
ends at the marginal state the seed describes (q0 = p1/ν0 at its foot, to one
burst), independent of T_r (T_r = 2, 3, 6, 12 s: a within 0.1 %).  Take
T_r ≳ 2 a/v0 and a duration ≳ 6 T_r.

Rigid-particle limit: (6.2) is for rigid particles; in the elastic model the
peak of σ12/|σ22| in simple shear (h11 = h33 = 0 kinematics) falls short of
1/ν0 because the friction already drops with the elastic-scale dilation: by
1.3–3 % for k = μ = 1e8 Pa at p = 1–5e4 Pa, 0.3–0.8 % for 1e9 Pa.  This
problem therefore defaults to k = μ = 1e9 Pa (``material_defaults``), which
puts (6.2) within ~0.5 % of the model's own limit.

Cost: Newton takes 7–15 iterations a step here (the loosened layer carries
its pressure through ϰγ − θ ~ p/k with a steep ϰ(ρ): a very stiff, nonsmooth
volumetric response); ``solver.snes_max_it = 40`` avoids step cuts (the
defaults run in ~10 s, 1200 steps).

Measurements (current configuration; depth d = x2_plate − x2, x2 = ξ2 + u2;
velocity v = (u − u_{n−1})/Δt of the last step; v_p the plate's speed):

* ``layer_thickness`` a = 2 ∫ v1 dx2 / v_p over the column — exact for the
  linear profile over a dead zone at rest, and an integral, hence insensitive
  to the profile's foot and to nodal noise; compared with (6.2);
* ``layer_thickness_1pct``: the depth at which v1 first falls to
  ``loading.rest_fraction`` (1 %) of v_p, linear interpolation between nodes;
  0.99 a for the exactly linear profile;
* ``dilated_thickness``: the depth at which the density first rises to
  (ρ* + ρ0)/2, from the quadrature points.

``results``: ``layer_thickness`` (m), ``predicted_layer_thickness`` ((6.2) with
ν0 = 1/``material.simple_shear_limit_ratio()`` = √(1/ϰ0² − 4/3) and
ρ* = ``material.rho_star``), ``predicted_layer_thickness_weightless``
(√(η ν0 v0/(ρ* g))), ``layer_thickness_rel_error`` (a/a(6.2) − 1),
``layer_thickness_1pct``, ``dilated_thickness``, ``shear_stress`` (Pa: the x1
traction of the plate on the layer, the Dirichlet reaction from the discrete
virtual work of a unit x1 displacement of the plate, with the committed
stress), ``predicted_shear_stress`` (q0 = η v0/a of (6.2)),
``onset_shear_stress`` (p0/ν0, the threshold of flow), ``interface_pressure``
p1 (Pa, −σ22 at depth a) and ``interface_stress_ratio`` q0/p1 (1/ν0 in the
seed's steady state; ``nu0`` is given), ``moving``, ``plate_velocity``,
``velocity_profile`` (``depth``, ``v1``, ``v1_predicted`` at the nodes: m, m/s),
``density_profile`` (``depth``, ``density`` at the quadrature points, kg/m³)
and ``steady_change`` (relative change of a over the last quarter of the run;
a warning is logged above 2 %).  History columns: ``plate_speed``,
``layer_thickness``, ``layer_thickness_1pct``, ``shear_stress``.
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
from fenicsgran.problems.column import ColumnProblem

log = logging.getLogger(__name__)

PLATE = 1
"""Facet (vertex) tag of the plate, ξ2 = 0."""

STEADY_TOLERANCE = 0.02
"""Relative change of the layer thickness over the last quarter of the run above which a warning is logged."""


@dataclass
class ShearLayerMesh:
    """``[mesh]``: the column under the plate."""

    depth: float = bounds(0.0, lo_open=True, default=3.0, doc="reference depth D of the column, m")
    cells: int = bounds(2, 100000, default=60, doc="cells over the depth")
    degree: int = bounds(1, 3, default=2)
    quadrature_degree: int = bounds(1, 8, default=3)


@dataclass
class ShearLayerLoading:
    """``[loading]``: the plate's pressure and speed, gravity and the time span."""

    plate_pressure: float = bounds(0.0, default=1.0e4, doc="p0, Pa (compression positive)")
    plate_speed: float = bounds(0.0, lo_open=True, default=1.0, doc="v0, m/s")
    ramp_time: float = bounds(0.0, default=2.0,
                              doc="T_r, s: plate speed v0 (1 − exp(−t/T_r)) (0: v0 from the start)")
    gravity: float = bounds(0.0, lo_open=True, default=9.81, doc="g, m/s²")
    duration: float = bounds(0.0, lo_open=True, default=12.0, doc="s")
    steps: int = bounds(1, 1000000, default=1200)
    rest_speed: float = bounds(0.0, default=1e-6, doc="plate speed below which the layer is at rest, m/s")
    rest_fraction: float = bounds(0.0, 1.0, lo_open=True, hi_open=True, default=0.01,
                                  doc="v1/v_plate marking the foot of the flowing layer (layer_thickness_1pct)")


class ShearLayer(ColumnProblem):
    formulation = "layer"
    displacement_dim = 2

    def __init__(self, cfg, comm, material):
        super().__init__(cfg, comm, material)
        m = cfg.mesh
        self.mesh = dmesh.create_interval(comm, m.cells, [-m.depth, 0.0])
        self.degree, self.quadrature_degree = m.degree, m.quadrature_degree
        fdim = self.mesh.topology.dim - 1
        self.mesh.topology.create_connectivity(fdim, self.mesh.topology.dim)
        top = np.sort(dmesh.locate_entities_boundary(self.mesh, fdim, lambda x: np.isclose(x[0], 0.0)))
        top = top.astype(np.int32)
        self.facet_tags = dmesh.meshtags(self.mesh, fdim, top, np.full(top.size, PLATE, dtype=np.int32))
        self.ds = ufl.Measure("ds", domain=self.mesh, subdomain_data=self.facet_tags)
        self.plate_u1 = fem.Constant(self.mesh, PETSc.ScalarType(0.0))
        self.history = []

    # --- physics ----------------------------------------------------------
    def dirichlet(self, V):
        fdim = self.mesh.topology.dim - 1
        bottom = dmesh.locate_entities_boundary(self.mesh, fdim, lambda x: np.isclose(x[0], -self.cfg.mesh.depth))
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

    def time_span(self):
        ld = self.cfg.loading
        return ld.duration, ld.duration / ld.steps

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
        self.plate_u1.value = self.plate_displacement(t)

    # --- predictions ------------------------------------------------------
    def predictions(self, sim):
        """(6.2), its weightless limit, q0 = η v0/a and the onset stress p0/ν0 (None without η, ρ*)."""
        from fenicsgran import analytic_hencky as ah
        mat, ld = self.material, self.cfg.loading
        eta, rho_star = mat.shear_viscosity, mat.critical_density
        nu0 = 1.0 / mat.simple_shear_limit_ratio()
        out = {"nu0": nu0, "onset_shear_stress": ld.plate_pressure / nu0}
        if not (eta and rho_star):
            return dict(out, predicted_layer_thickness=None, predicted_layer_thickness_weightless=None,
                        predicted_shear_stress=None)
        a = float(ah.plate_layer_thickness(ld.plate_pressure, eta, rho_star, ld.gravity, nu0, ld.plate_speed))
        return dict(out, predicted_layer_thickness=a,
                    predicted_layer_thickness_weightless=float(ah.plate_layer_thickness_weightless(
                        eta, rho_star, ld.gravity, nu0, ld.plate_speed)),
                    predicted_shear_stress=float(ah.plate_shear_stress(eta, ld.plate_speed, a)))

    # --- observables ------------------------------------------------------
    def start(self, sim):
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
        self._reaction_form = fem.form(forms.internal_virtual_work(sim, sim.qp.functions["stress"], self._w)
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
        """(a, a_1%) of the current profile, relative to the plate's current speed v1[0] (collective)."""
        flux = self._sum(self._flux_form)
        v_plate = float(v1[0])
        if v_plate <= 0.0:
            return 0.0, None
        return (2.0 * flux / v_plate,
                self._crossing(depth, v1, self.cfg.loading.rest_fraction * v_plate, rising=False))

    def _stress_profile(self, sim):
        """Quadrature-point depths (ascending), density and σ22 (all ranks)."""
        x2 = compat.eval_expression(self._x2_q, self.mesh, sim.qp.cells[: sim.qp.n_owned]).ravel()
        depth = self._plate_height(sim) - x2
        rho = sim.qp.owned("density").ravel()
        s22 = sim.qp.owned("stress")[:, 1, 1]
        return self._gather_sorted(depth, rho, s22)

    def observe(self, sim):
        depth, v1 = self._profile(sim)
        a, a_foot = self._thickness(depth, v1)
        q = self._sum(self._reaction_form)
        self.history.append((sim.t, a))
        return {"plate_speed": float(v1[0]), "layer_thickness": a,
                "layer_thickness_1pct": a_foot if a_foot is not None else float("nan"), "shear_stress": q}

    def progress(self, row):
        return (f"plate {row['plate_speed']:.4g} m/s  layer {row['layer_thickness']:.4f} m"
                f" (1% foot {row['layer_thickness_1pct']:.4f} m)  traction {row['shear_stress'] / 1e3:.4g} kPa")

    # --- results ----------------------------------------------------------
    def results(self, sim) -> dict:
        ld = self.cfg.loading
        depth, v1 = self._profile(sim)
        a, a_foot = self._thickness(depth, v1)
        q = self._sum(self._reaction_form)
        out = dict(self._pred)
        a_pred = out["predicted_layer_thickness"]
        d_q, rho_q, s22_q = self._stress_profile(sim)
        rho_star = self.material.critical_density
        dilated = (self._crossing(d_q, rho_q, 0.5 * (rho_star + self._density0()), rising=True)
                   if rho_star else None)
        p1 = float(np.interp(a, d_q, -s22_q)) if a > 0 else None
        # steadiness: relative change of a over the last quarter of the run
        hist = np.array(self.history) if self.history else np.zeros((0, 2))
        earlier = hist[hist[:, 0] <= 0.75 * sim.t]
        steady_change = float((a - earlier[-1, 1]) / a) if len(earlier) and a > 0 else None
        if self.comm.rank == 0 and (steady_change is None or abs(steady_change) > STEADY_TOLERANCE):
            log.warning("the flowing layer is not steady: its thickness changed by %s over the last quarter"
                        " of the run (lengthen loading.duration or loading.ramp_time)",
                        "?" if steady_change is None else f"{steady_change:.2%}")
        v_pred = (ld.plate_speed * np.clip(1 - depth / a_pred, 0.0, None)).tolist() if a_pred else None
        out.update({
            "layer_thickness": a,
            "layer_thickness_1pct": a_foot,
            "dilated_thickness": dilated,
            "layer_thickness_rel_error": (a / a_pred - 1.0) if a_pred else None,
            "shear_stress": q,
            "interface_pressure": p1,
            "interface_stress_ratio": q / p1 if p1 else None,
            "plate_velocity": float(v1[0]),
            "moving": bool(v1[0] > ld.rest_speed),
            "steady_change": steady_change,
            "plate_pressure": ld.plate_pressure,
            "plate_speed": ld.plate_speed,
            "velocity_profile": {"depth": depth.tolist(), "v1": v1.tolist(), "v1_predicted": v_pred},
            "density_profile": {"depth": d_q.tolist(), "density": rho_q.tolist()},
        })
        return out

    def plots(self, writer, results):
        if self.comm.rank != 0:
            return
        plt = plotting.pyplot()
        ld = self.cfg.loading
        prof, dens = results["velocity_profile"], results["density_profile"]
        depth, v1 = np.array(prof["depth"]), np.array(prof["v1"])
        a, a_pred = results["layer_thickness"], results.get("predicted_layer_thickness")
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
