"""Granular layer on a rough inclined plane under gravity (Hencky-cone seed, §5).

Setting: a 1D column across the layer (interval mesh in the reference height above the plane
ξ2 ∈ [0, a0]; the seed's depth is a0 − ξ2), unknowns u1 along the slope and u2 normal to it,
total Lagrangian with the kinematics (5.1).
The plane (ξ2 = 0) is rough (u = 0); the free surface (ξ2 = a0) is traction free; gravity
ρ0 g (sin α, −cos α) per unit reference volume; slow motion (no inertia), as in (5.5).  Below
the onset slope α0 (cot α0 = ν0 = √(1/ϰ0² − 4/3)) the layer comes to rest; above it, it
dilates to κ* = ρ0/ρ* and flows with the steady profile (5.9).

``results``: ``moving`` (surface speed above ``loading.rest_speed``, m/s, > 0),
``onset_slope_deg`` (analytic α0 of the model's friction: ϰ0 for the Hencky-cone model),
``slope_deg``, ``surface_velocity`` (m/s, along the slope), ``velocity_profile`` (``x2``,
``v1``: current height above the plane (m) and speed (m/s) of the nodes),
``steady_profile_rel_error`` (relative L2 error of v1 against (5.9) over the current layer),
``steady_surface_velocity`` (m/s) and ``steady_thickness`` a* = a0 κ* (m) of (5.9),
``thickness`` (m), ``stretch_profiles`` (κ at the quadrature points' reference heights ξ2 at
the recorded times).

Derivation and design notes: docs/inclined_plane.md.

The ``steady_*`` keys are null where (5.9) does not apply, and ``closed_form_note`` says why:
with ``material.kappa_star`` > 0 (the critical state has friction) and for a model without a
critical density and a Newtonian viscosity (Nikolaevskii).  Below the onset slope they are null
too (the layer is at rest) and ``velocity_profile.png`` leaves (5.9) out, its title saying so.
With adhesion (Nikolaevskii ``material.H`` > 0) ``onset_slope_deg`` is null and
``onset_slope_note`` says why: the onset then depends on the layer's weight against H.

Snapshots: ``loading.snapshots`` stretch profiles (at most ``loading.steps``) at the times
duration·i/snapshots, each recorded at the first step that reaches its time and labelled with
that step's time; with ``loading.until_steady`` they cover [0, ``loading.duration``] only (the
state after it, up to the steady stop, is not profiled).  When fewer are recorded (steps longer
than the spacing, a run that stops early) ``stretch_profiles_note`` says why and the log warns.
"""
from __future__ import annotations

import logging
import math
from dataclasses import dataclass

import numpy as np
import ufl
from dolfinx import fem, mesh as dmesh
from mpi4py import MPI

from fenicsgran import compat, plotting
from fenicsgran.schema import bounds, require
from fenicsgran.problems.spec import ProblemSpec
from fenicsgran.problems.column import ColumnProblem, SteadyLoading

log = logging.getLogger(__name__)


@dataclass
class LayerMesh:
    """``[mesh]``: the layer column."""

    thickness: float = bounds(0.0, lo_open=True, default=1.0, doc="initial thickness a0, m")
    cells: int = bounds(2, 100000, default=40, doc="cells across the layer")
    degree: int = bounds(1, 3, default=2)
    quadrature_degree: int = bounds(1, 8, default=3)


@dataclass
class InclinedPlaneLoading(SteadyLoading):
    """``[loading]``: slope, gravity and the time span."""

    slope_deg: float = bounds(0.0, 90.0, lo_open=True, hi_open=True, default=45.0, doc="α, deg")
    gravity: float = bounds(0.0, lo_open=True, default=9.81, doc="g, m/s²")
    duration: float = bounds(0.0, lo_open=True, default=4.0, doc="s")
    steps: int = bounds(1, 1000000, default=200)
    rest_speed: float = bounds(0.0, lo_open=True, default=1e-6,
                               doc="surface speed below which the layer is at rest, m/s (> 0)")
    snapshots: int = bounds(0, 1000, default=8,
                            doc="stretch profiles recorded at equal times over loading.duration "
                                "(at most loading.steps)")

    def validate(self):
        """Require at most one stretch profile per nominal step (``snapshots`` ≤ ``steps``: a
        step passing several snapshot times records one profile); then the column's time-span
        checks."""
        require(self.snapshots <= self.steps,
                f"loading.snapshots = {self.snapshots!r} is more than loading.steps = "
                f"{self.steps!r}: at most one stretch profile is recorded per step (set "
                f"loading.snapshots ≤ {self.steps!r}; its default is "
                f"{type(self).__dataclass_fields__['snapshots'].default})")
        super().validate()


class InclinedPlane(ColumnProblem):
    """The inclined plane: a column across the layer under gravity (see the module docstring)."""

    steady_monitors = ("surface_velocity", "thickness")

    def steady_floor(self, key: str) -> float:
        """The surface speed's change is measured against ``loading.rest_speed`` at least: a layer
        at rest below the onset slope is steady, its round-off speed notwithstanding."""
        return self.cfg.loading.rest_speed if key == "surface_velocity" else 0.0

    formulation = "layer"
    displacement_dim = 2

    def __init__(self, cfg, comm, material):
        super().__init__(cfg, comm, material)
        m = cfg.mesh
        self.mesh = dmesh.create_interval(comm, m.cells, [0.0, m.thickness])
        self.degree, self.quadrature_degree = m.degree, m.quadrature_degree
        self.alpha = math.radians(cfg.loading.slope_deg)
        self.snapshots = []

    # --- physics ----------------------------------------------------------
    def dirichlet(self, V):
        """The rough plane: u = 0 at ξ2 = 0."""
        bottom = dmesh.locate_entities_boundary(self.mesh, 0, lambda x: np.isclose(x[0], 0.0))
        dofs = fem.locate_dofs_topological(V, 0, bottom)
        zero = fem.Function(V)
        return [fem.dirichletbc(zero, dofs)]

    def external_work(self, v):
        """Gravity ρ0 g (sin α, −cos α) per unit reference volume."""
        g, rho0 = self.cfg.loading.gravity, self._density0()
        return (rho0 * g * (math.sin(self.alpha) * v[0] - math.cos(self.alpha) * v[1])
                * ufl.dx(domain=self.mesh))

    def set_load(self, t):
        """Nothing: gravity acts in full from t = 0."""
        pass

    # --- observables ------------------------------------------------------
    def start(self, sim):
        """Nodes, the stretch expression, the (5.9) error forms and the snapshot times."""
        V1, self._map1 = sim.V.sub(0).collapse()
        V2, self._map2 = sim.V.sub(1).collapse()
        x = V1.tabulate_dof_coordinates()[:, 0]
        n_owned = V1.dofmap.index_map.size_local
        self._xi_nodes = x[:n_owned]
        self._owned = n_owned
        self.xi_q = sim.qp.evaluate(ufl.SpatialCoordinate(self.mesh))[:, 0]
        a0 = self.cfg.mesh.thickness
        self._top = np.isclose(self._xi_nodes, a0)
        self._v = fem.Function(sim.V)
        # stretch κ = ∂x2/∂ξ2 = ρ0/ρ at the quadrature points (any model)
        self._stretch_expr = fem.Expression(1 + sim.u[1].dx(0), sim.qp.points)
        # steady profile (5.9) in the current coordinate x2 = ξ2 + u2, over the current layer
        rho_star, eta = self.material.critical_density, self.material.shear_viscosity
        self._steady = None
        # the seed's (5.9) needs a Newtonian critical state; why not, for a model that has one
        # (friction at ρ*), or has no ρ* and η at all (the Nikolaevskii model)
        self._closed_form_note = (
            self.material.closed_form_note() if rho_star and eta else
            f"the model {self.material.name!r} has no critical density ρ* with a Newtonian "
            f"viscosity η, so the seed's steady profile (5.9) does not apply: no steady "
            f"prediction is given")
        if rho_star and eta and self.material.newtonian_critical_state:
            g = self.cfg.loading.gravity
            a_star = a0 * self._density0() / rho_star
            x2 = ufl.SpatialCoordinate(self.mesh)[0] + sim.u[1]
            v_ex = rho_star * g * (2 * a_star * x2 - x2**2) * math.sin(self.alpha) / (2 * eta)
            stretch = 1 + sim.u[1].dx(0)
            self._err_form = fem.form((self._v[0] - v_ex) ** 2 * stretch * ufl.dx(domain=self.mesh))
            self._ref_form = fem.form(v_ex**2 * stretch * ufl.dx(domain=self.mesh))
            self._steady = (a_star, rho_star, eta)
        t_end = self.cfg.loading.duration
        n = self.cfg.loading.snapshots
        self._snapshot_times = list(np.linspace(t_end / n, t_end, n)) if n else []
        self._snapshots_merged = 0

    def observe(self, sim):
        """History row: surface speed (m/s), thickness (m), min and max stretch; snapshots κ."""
        v = self._velocity(sim)
        u = sim.u.x.array
        v1 = v[self._map1][: self._owned]
        u2 = u[self._map2][: self._owned]
        top_v = self.comm.allreduce(float(v1[self._top].max()) if self._top.any() else -np.inf,
                                    op=MPI.MAX)
        top_u2 = self.comm.allreduce(float(u2[self._top].max()) if self._top.any() else -np.inf,
                                     op=MPI.MAX)
        stretch = compat.eval_expression(self._stretch_expr, self.mesh,
                                         sim.qp.cells[: sim.qp.n_owned]).ravel()
        kmax = self.comm.allreduce(float(stretch.max()) if stretch.size else -np.inf, op=MPI.MAX)
        kmin = self.comm.allreduce(float(stretch.min()) if stretch.size else np.inf, op=MPI.MIN)
        due = [s for s in self._snapshot_times if sim.t >= s * (1 - 1e-9)]
        if due:
            # one profile for every snapshot time this step passed (a long step passes several)
            del self._snapshot_times[: len(due)]
            self._snapshots_merged += len(due) - 1
            xs = self.comm.gather(self.xi_q, root=0)
            ks = self.comm.gather(stretch, root=0)
            if self.comm.rank == 0:
                xi = np.concatenate(xs)
                order = np.argsort(xi)
                self.snapshots.append({"time": sim.t, "xi2": xi[order].tolist(),
                                       "stretch": np.concatenate(ks)[order].tolist()})
        self._last = {"surface_velocity": top_v, "thickness": self.cfg.mesh.thickness + top_u2,
                "stretch_max": kmax, "stretch_min": kmin}
        return self.track_steady(sim.t, dict(self._last))

    def progress(self, row):
        """Log text: surface speed, thickness, stretch range."""
        return (f"surface v1 {row['surface_velocity']:.4g} m/s  thickness {row['thickness']:.5f} m"
                f"  stretch {row['stretch_min']:.4f}..{row['stretch_max']:.4f}")

    # --- results ----------------------------------------------------------
    def cohesionless_onset_slope_deg(self):
        """α0 = arctan k (deg), k the model's limit ratio τ/σ in simple shear at rest.

        Hencky-cone: k = 1/ν0 (cot α0 = ν0, seed §5); Nikolaevskii: k of its
        (5.5), cos ψ sin φ/(1 − sin ψ sin φ), without adhesion.
        """
        return math.degrees(math.atan(self.material.simple_shear_limit_ratio()))

    def onset_slope_note(self):
        """Why ``onset_slope_deg`` is null, or None: with adhesion H > 0 (Pa) the limit shear
        at the plane, ρ0 g a0 sin α, is k (ρ0 g a0 cos α) plus a cohesive part, so the onset
        depends on the layer's weight ρ0 g a0 against H, not on the slope alone; the
        cohesionless α0 is only a lower bound of it."""
        H = self.material.cone_at_rest()[1]
        if not H > 0:
            return None
        weight = self._density0() * self.cfg.loading.gravity * self.cfg.mesh.thickness
        return (f"with the adhesion material.H = {H:g} Pa the onset of flow depends on the "
                f"layer's weight ρ0 g a0 = {weight:.4g} Pa against H, not on the slope alone: the "
                f"cohesionless α0 = {self.cohesionless_onset_slope_deg():.4g}° is only a lower "
                f"bound, so no onset slope is given")

    def results(self, sim) -> dict:
        """The summary's ``results`` (keys in the module docstring)."""
        v = self._velocity(sim) if sim.dt_prev else np.zeros_like(sim.u.x.array)
        x2 = self._xi_nodes + sim.u.x.array[self._map2][: self._owned]
        v1 = v[self._map1][: self._owned]
        xs, vs = self.comm.gather(x2, root=0), self.comm.gather(v1, root=0)
        profile = None
        if self.comm.rank == 0:
            x_all, v_all = np.concatenate(xs), np.concatenate(vs)
            order = np.argsort(x_all)
            profile = {"x2": x_all[order].tolist(), "v1": v_all[order].tolist()}
        profile = self.comm.bcast(profile, root=0)
        row = getattr(self, "_last", {})
        snapshots = self.comm.bcast(self.snapshots, root=0)
        onset_note = self.onset_slope_note()
        out = {"moving": bool(row.get("surface_velocity", 0.0) > self.cfg.loading.rest_speed),
               "onset_slope_deg": None if onset_note else self.cohesionless_onset_slope_deg(),
               "slope_deg": self.cfg.loading.slope_deg,
               "surface_velocity": row.get("surface_velocity"),
               "thickness": row.get("thickness"),
               "velocity_profile": profile,
               "stretch_profiles": snapshots,
               # the (5.9) keys: null unless computed below
               "steady_profile_rel_error": None, "steady_surface_velocity": None,
               "steady_thickness": None}
        if onset_note:
            out["onset_slope_note"] = onset_note
        if self._closed_form_note:
            out["closed_form_note"] = self._closed_form_note
        elif self._steady and out["slope_deg"] > self.cohesionless_onset_slope_deg():
            # (below the onset slope the layer is at rest: no steady flow to compare with (5.9))
            err = self.comm.allreduce(fem.assemble_scalar(self._err_form), op=MPI.SUM)
            ref = self.comm.allreduce(fem.assemble_scalar(self._ref_form), op=MPI.SUM)
            out["steady_profile_rel_error"] = math.sqrt(err / ref) if ref > 0 else None
            a_star, rho_star, eta = self._steady
            out["steady_surface_velocity"] = (rho_star * self.cfg.loading.gravity * a_star**2
                                              * math.sin(self.alpha) / (2 * eta))
            out["steady_thickness"] = a_star
        elif self._steady:
            out["closed_form_note"] = (
                f"slope {out['slope_deg']:g}° is below the onset slope α0 = "
                f"{self.cohesionless_onset_slope_deg():.4g}°: the layer is at rest, there is no "
                f"steady flow to compare with (5.9)")
        wanted = self.cfg.loading.snapshots
        if len(snapshots) < wanted:
            why = []
            if self._snapshots_merged:
                why.append(f"{self._snapshots_merged} snapshot time(s) fell in the same step as "
                           f"another (steps longer than loading.duration/loading.snapshots)")
            if self._snapshot_times:
                why.append(f"the run ended at t = {sim.t:.4g} s before {len(self._snapshot_times)}"
                           f" snapshot time(s)")
            out["stretch_profiles_note"] = (f"{len(snapshots)} of the {wanted} stretch profiles "
                                            f"recorded: {'; '.join(why)}")
            if self.comm.rank == 0:
                log.warning("%s", out["stretch_profiles_note"])
        out.update(self.steady_results("the layer"))
        return out

    def plots(self, writer, results):
        """``velocity_profile.png`` against (5.9) and ``stretch_profiles.png`` against (5.5).

        The seed's curves only where they apply (:meth:`_ode_profiles`; (5.9) where the results
        give it, ``steady_thickness`` not null): with ``material.kappa_star`` > 0 the FE curves
        alone, and below the onset slope (the layer at rest) no (5.9), the title saying so.
        """
        if self.comm.rank != 0:
            return
        plt = plotting.pyplot()
        prof = results["velocity_profile"]
        fig, ax = plt.subplots(figsize=(5.0, 4.0))
        ax.plot(prof["v1"], prof["x2"], "o", ms=3, label="FE")
        title = f"inclined plane α = {self.cfg.loading.slope_deg:g}°"
        if self._steady and results["steady_thickness"] is not None:
            a_star, rho_star, eta = self._steady
            x = np.linspace(0, a_star, 100)
            v = (rho_star * self.cfg.loading.gravity * (2 * a_star * x - x**2)
                 * math.sin(self.alpha) / (2 * eta))
            ax.plot(v, x, "-", label="steady (5.9)")
        elif self._steady:
            title += (f"\nbelow the onset slope α0 = {self.cohesionless_onset_slope_deg():.3g}°: "
                      f"at rest, no steady flow (5.9)")
        else:
            title += f"\nno steady profile (5.9) for the {self.material.name} model"
        ax.set_xlabel("v1 (m/s)")
        ax.set_ylabel("current height above the plane x2 (m)")
        ax.legend()
        ax.set_title(title, fontsize=9)
        plotting.save(fig, writer, "velocity_profile.png", dpi=120)
        if self.snapshots:
            fig, ax = plt.subplots(figsize=(5.0, 4.0))
            ode = self._ode_profiles()
            for i, snap in enumerate(self.snapshots):
                line, = ax.plot(snap["stretch"], snap["xi2"], "-",
                                label=f"t = {snap['time']:.3g} s")
                if ode is not None:
                    ax.plot(ode[1][i], ode[0], "--", color=line.get_color(), lw=1)
            ax.ticklabel_format(axis="x", useOffset=False)
            ax.set_xlabel("stretch κ = ρ0/ρ")
            ax.set_ylabel("reference height above the plane ξ2 (m)")
            if ode is not None:
                title = "FE (solid) and the seed's ODE (5.5) (dashed)"
            else:
                title = ("FE (no seed ODE: (5.5) has the law (1.8), ϰ* = 0)"
                         if self._closed_form_note and self.material.critical_density
                         else "FE")
            ax.set_title(title)
            ax.legend(fontsize=7)
            plotting.save(fig, writer, "stretch_profiles.png", dpi=120)

    def _ode_profiles(self):
        """(ξ2 (m), κ(t, ξ2)) of the seed's slow-motion ODE (5.5) at the snapshot times, or None.

        (5.5) is written with the friction law (1.8), ϰ = ϰ0 β^n (ϰ* = 0): None for a model
        without that law (no ρ*, η, m or n) and for ``material.kappa_star`` > 0
        (``Material.newtonian_critical_state`` false), where the results' closed forms are
        null too (``closed_form_note``).
        """
        mat = self.material
        rho0, rho_star, eta, m, n = (mat.reference_density, mat.critical_density,
                                     mat.shear_viscosity, mat.bulk_viscosity,
                                     mat.friction_exponent)
        if None in (rho0, rho_star, eta, m, n) or not mat.newtonian_critical_state:
            return None
        from fenicsgran.analytic_hencky import inclined_plane_transient
        a0, g = self.cfg.mesh.thickness, self.cfg.loading.gravity
        xi = np.linspace(0.0, a0, 41)
        R = rho0 * g * a0**2 / eta          # with the velocity scale v0 = 1 m/s
        times = [snap["time"] / a0 for snap in self.snapshots]
        kappa = inclined_plane_transient(xi / a0, times, self.cfg.loading.slope_deg, R, m / eta,
                                         mat.cone_at_rest()[0], rho0 / rho_star, n)
        return xi, kappa


SPEC = ProblemSpec(
    name="inclined_plane", problem=InclinedPlane,
    description="granular layer flowing down a rough inclined plane (1D column, finite strain)",
    mesh_config=LayerMesh, loading_config=InclinedPlaneLoading,
    models=("hencky_cone", "nikolaevskii"), default_model="hencky_cone")
