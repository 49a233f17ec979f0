"""Hopper (silo): filling under gravity, then the onset of discharge through the opened outlet.

Geometry (:mod:`geometries.hopper`): a bin of width B over a converging section of half-angle θ_w
(to the vertical) ending in an outlet of width D at y = 0; ``mesh.geometry`` ``"plane"`` (plane
strain, half section, u_x = 0 on x = 0, rates per unit thickness) or ``"conical"``
(axisymmetric, u_r = 0 on the axis).  Walls (``loading.wall``): ``rough`` (u = 0), ``smooth``
(normal penalty) or ``frictional`` (the penalty and a regularized Coulomb friction, angle φ_w).
Filling: the outlet closed by a gate, gravity ramped and held; then the gate opens and the fill
discharges with inertia until the outlet centre has moved ``discharge_distance`` D, det F falls
below ``min_jacobian``, or ``discharge_max_time`` has passed.

``results``: ``geometry``, ``wall``, ``half_angle_deg``, ``stop_reason``; ``discharge_rate``
(kg/(s·m) of the whole plane hopper, kg/s conical) and ``discharge_volume_rate`` (m²/s, m³/s:
the mass rate over ρ0, i.e. in reference volume) through the material outlet;
``outlet_displacement`` (m), ``outlet_speed`` (m/s) of the outlet centre, downward positive;
``moving_fraction`` (the reference-volume fraction of the fill faster than both
``moving_threshold`` × the centre-line speed at its height and the floor
:data:`MOVING_SPEED_FLOOR` √(g D)) and ``flow_pattern`` (``"mass"`` if ≥ ``mass_flow_fraction``,
else ``"funnel"``), both None unless the outlet has discharged (its centre has moved
``discharge_distance`` D), ``flow_pattern_note`` then saying why ("no discharge": an arrested
outlet; "stopped before the discharge"; None when classified); ``wall_normal_stress_max`` (Pa,
compression positive, the largest over the run) and ``min_jacobian`` (the smallest det F at a
quadrature point over the run); ``wall_stresses_filled`` / ``wall_stresses_end`` (at the end of
the filling and of the run: the cells along both walls, the converging wall below y_t and the
bin wall above it, in one list sorted by ``y``, the reference height of the cell centroid (m);
``normal_stress`` σ_n = −n·σ·n Pa compression positive, ``shear_stress`` τ = t·σ·n Pa with
t = (−n_y, n_x) the upward wall tangent: τ > 0 is the wall's traction on the material pointing
up the wall, the wall carrying the fill); ``free_surface`` (current ``x``, ``y``: m);
``outlet_velocity`` (``x`` the reference distance from the centre line m, ``v_y`` m/s, upward
positive); ``filling`` (at the end of the hold; None without a bin, H_f ≤ y_t + h:
``depth``, ``vertical_stress``, ``horizontal_stress``, ``hydrostatic``,
``hydrostatic_max_rel_error`` — the slice averages of σ_v, σ_h (Pa) at reference depths (m),
ρ0 g z and max |σ_v/(ρ0 g z) − 1| in the Janssen window, an error for smooth walls and the
wall's share of the weight for rough and frictional ones — and, for frictional walls only,
``janssen``: the fit's ``K``, ``rel_rms``, ``hydraulic_radius`` (m), ``mu_w``,
``saturation_stress`` γ R_h/(μ_w K) (Pa), ``fit_note``
(:func:`fenicsgran.analytic.janssen_fit`), with the wall's ``wall_ratio_K`` σ_n/σ_v and
``wall_friction_mobilization`` |τ_w|/(μ_w σ_n) over the fit's depth window,
:func:`wall_janssen_ratios`); ``harris`` (the Harris near-surface field fitted to the upper bin,
:func:`fenicsgran.analytic.harris_fit`: ``k``, ``A``, ``nu_deg``, ``r2``, ``rel_rms``,
``v1_ratio``, ``points``, the measured ``density_rate``, ``dilatancy_parameter`` Λ;
``predicted_density_rate`` −k tan ν (1/s), None with a ``closed_form_note`` for the conical
hopper, no discharge, a fill ending in the converging section, k ≤ 0 or a k not resolved,
:func:`harris_density_prediction`).  history.csv's ``kinetic_energy`` and ``gravity_work`` (the
work of the ramped gravity since the start) are J per metre of the meshed half section in plane
flow (half the whole hopper's, unlike ``discharge_rate``), J of the whole cone.

Derivation and design notes: docs/hopper.md ("Formulation details").
"""
from __future__ import annotations

import logging
import math
from dataclasses import dataclass

import numpy as np
import ufl
from dolfinx import fem
from mpi4py import MPI
from petsc4py import PETSc

from fenicsgran import analytic, compat, contact, forms
from fenicsgran.schema import MAX_STEPS, bounds, require
from fenicsgran.contact import FRICTIONAL_WALL
from fenicsgran.kinematics import GRADIENTS, VOLUME_WEIGHTS
from fenicsgran.problems.base import SolidProblem
from fenicsgran.problems.spec import ProblemSpec


log = logging.getLogger(__name__)


@dataclass
class HopperMesh:
    """``[mesh]``: hopper geometry (m) and its discretization."""

    geometry: str = bounds(choices=("plane", "conical"), default="plane",
                           doc="plane-flow wedge hopper (half section) or axisymmetric "
                               "conical hopper")
    bin_width: float = bounds(0.0, lo_open=True, default=0.4,
                              doc="B, m (diameter for the conical hopper)")
    bin_height: float = bounds(0.0, lo_open=True, default=0.6,
                               doc="height of the vertical walls, m")
    half_angle_deg: float = bounds(0.0, 80.0, lo_open=True, default=20.0,
                                   doc="θ_w, half-angle of the converging walls to the "
                                       "vertical, deg")
    outlet_width: float = bounds(0.0, lo_open=True, default=0.08,
                                 doc="D, m (diameter when conical)")
    fill_height: float = bounds(0.0, lo_open=True, default=0.8, doc="H_f above the outlet, m")
    size: float = bounds(0.0, lo_open=True, default=0.025, doc="element size, m")
    outlet_size: float = bounds(0.0, lo_open=True, default=0.01,
                                doc="element size at the outlet, m")
    degree: int = bounds(1, 3, default=2)
    quadrature_degree: int = bounds(1, 6, default=2)

    @property
    def transition_height(self) -> float:
        """y_t (m): the height of the top of the converging section."""
        from geometries import hopper as geo
        return geo.transition_height(self.bin_width, self.outlet_width, self.half_angle_deg)

    def validate(self):
        """Require D < B, a fill within the hopper and away from y_t, and mesh sizes that fit (an
        outlet element at most half the outlet and at most ``size``: the mesher's refinement only
        refines, and the wall contact fades over half an outlet element)."""
        require(self.outlet_width < self.bin_width,
                f"mesh.outlet_width = {self.outlet_width!r} is outside the allowed range (0, "
                f"bin_width = {self.bin_width!r})")
        top = self.transition_height + self.bin_height
        require(self.fill_height <= top,
                f"mesh.fill_height = {self.fill_height!r} is outside the allowed range "
                f"(0, {top:g}] "
                "(the converging section plus the bin)")
        yt = self.transition_height
        require(self.fill_height <= yt or self.fill_height >= yt + self.size,
                f"mesh.fill_height = {self.fill_height!r} is within one element size of "
                f"the top of the converging section ({yt:g} m): end the fill below it or at least "
                "mesh.size above it")
        require(self.size <= 0.25 * self.bin_width,
                f"mesh.size = {self.size!r} is outside the allowed range (0, "
                f"{0.25 * self.bin_width:g}]")
        require(self.outlet_size <= 0.5 * self.outlet_width,
                f"mesh.outlet_size = {self.outlet_size!r} is outside the allowed range (0, "
                f"{0.5 * self.outlet_width:g}]")
        require(self.outlet_size <= self.size,
                f"mesh.outlet_size = {self.outlet_size!r} is outside the allowed range (0, "
                f"mesh.size = {self.size!r}] (the outlet refinement cannot coarsen the mesh)")


@dataclass
class HopperLoading:
    """``[loading]``: gravity, walls, and the two stages."""

    gravity: float = bounds(0.0, lo_open=True, default=9.81, doc="g, m/s²")
    bulk_density: float = bounds(0.0, lo_open=True, default=1600.0,
                                 doc="ρ0 for models without a density (kg/m³); else material.rho0")
    wall: str = bounds(choices=("rough", "smooth", "frictional"), default="smooth")
    wall_friction_deg: float = bounds(0.0, 60.0, default=20.0, doc="φ_w of a frictional wall, deg",
                                      only_for=FRICTIONAL_WALL)
    wall_penalty: float = bounds(1.0, 1e6, default=100.0,
                                 doc="k_n h/M of the wall and gate penalty")
    wall_slip_regularization: float = bounds(0.0, lo_open=True, default=1e-7,
                                             doc="v_ε of the regularized wall friction "
                                                 "while filling, m/s", only_for=FRICTIONAL_WALL)
    discharge_slip_regularization: float = bounds(0.0, lo_open=True, default=1e-3,
                                                  doc="v_ε of the wall friction during the "
                                                      "discharge, m/s", only_for=FRICTIONAL_WALL)
    fill_time: float = bounds(0.0, lo_open=True, default=1.0, doc="gravity ramp, s")
    settle_time: float = bounds(0.0, default=0.5,
                                doc="hold at full gravity before the outlet opens, s")
    fill_steps: int = bounds(1, 100000, default=10,
                             doc="steps of the ramp (and as many per unit hold)")
    dynamic_filling: bool = bounds(default=True,
                                   doc="inertia also while filling (settles material "
                                       "that loses its support, e.g. at the free surface by a "
                                       "rough wall); else quasi-static")
    opening_time: float = bounds(0.0, default=0.01,
                                 doc="the gate's support decays over this time (s); 0 "
                                     "opens it at once")
    discharge_dt: float = bounds(0.0, lo_open=True, default=2e-3,
                                 doc="nominal step of the discharge, s")
    discharge_max_time: float = bounds(0.0, lo_open=True, default=1.0, doc="s")
    discharge_distance: float = bounds(0.0, lo_open=True, default=0.5,
                                       doc="stop when the outlet centre has moved this "
                                           "multiple of D (the discharge: the flow pattern and "
                                           "the Harris prediction need it)")
    min_jacobian: float = bounds(0.0, 1.0, lo_open=True, hi_open=True, default=0.3,
                                 doc="stop when det F falls below this at a quadrature point "
                                     "(mesh quality)")
    moving_threshold: float = bounds(0.0, 1.0, lo_open=True, hi_open=True, default=0.1,
                                     doc="speed, relative to the centre-line speed at the same "
                                         "height, above which material moves (and above "
                                         "1e-5 √(g D))")
    mass_flow_fraction: float = bounds(
        0.0, 1.0, lo_open=True, default=0.9,
        doc="moving fraction at or above which the flow is mass flow")
    slices: int = bounds(4, 200, default=12,
                         doc="depth slices of the vertical-stress profile in the bin (4 at least: "
                             "the Janssen fit needs 3 in its window, the upper 3/4 of the depth)")

    def validate(self):
        """Require a frictional wall to have friction (φ_w > 0: a frictionless wall is the smooth
        one, and with μ_w = 0 Janssen's K is undetermined), a gate that has opened before the run
        ends (``opening_time`` < ``discharge_max_time``), and a discharge of at most
        :data:`~fenicsgran.schema.MAX_STEPS` nominal steps (``discharge_max_time``/
        ``discharge_dt``) that move the time after the opening."""
        require(self.wall != "frictional" or self.wall_friction_deg > 0,
                f"loading.wall_friction_deg = {self.wall_friction_deg!r} is outside the allowed "
                'range (0, 60] of a frictional wall: for a frictionless wall set loading.wall = '
                '"smooth"')
        require(self.opening_time < self.discharge_max_time,
                f"loading.opening_time = {self.opening_time!r} is outside the allowed range "
                f"[0, loading.discharge_max_time = {self.discharge_max_time!r}) (the gate would "
                "still be closing when the run ends)")
        t_open = self.fill_time + self.settle_time
        n = self.discharge_max_time / self.discharge_dt
        require(n <= MAX_STEPS and t_open + self.discharge_dt != t_open,
                f"loading.discharge_dt = {self.discharge_dt!r} gives {n:.3g} discharge steps "
                f"(loading.discharge_max_time/discharge_dt; at most {MAX_STEPS:.0e}, each "
                f"resolvable after the opening at t = {t_open:g} s)")


JANSSEN_WINDOW = 0.75
"""The Janssen fit and the wall's ratios use the bin to this fraction of its fill depth
H_f − y_t − h (the slices and wall cells below it feel the converging section)."""

MOVING_SPEED_FLOOR = 1e-5
"""The moving rule's absolute floor, a fraction of √(g D) (m/s; the outlet's free-fall speed
scale, g the full gravity): material slower than it never moves, so the elastic or numerical
creep of an arrested fill (1e-11 m/s over an arch, 1e-8 m/s behind a gate still closing) is
no flow.  8.9e-6 m/s for the default D = 0.08 m, against 2.6e-3 m/s in the upper bin when the
demo's outlet has moved D/2."""


def wall_janssen_ratios(walls, z_slices, sigma_v, fill_height, y_bottom, window, mu_w):
    """The bin wall's Janssen ratios over the fit's depth window (medians over the wall cells).

    ``walls`` as :meth:`Hopper._wall_stresses` (``y`` m, ``normal_stress`` σ_n Pa compression
    positive, ``shear_stress`` τ_w Pa); ``z_slices``, ``sigma_v`` the slice depths (m) and
    slice-averaged σ_v (Pa) of the profile; the wall cells above ``y_bottom`` (m: the bin) at
    reference depths z = ``fill_height`` − y ≤ ``window`` (m), where the slice σ_v (interpolated)
    exceeds 5 % of its largest value, count.  Returns ``wall_ratio_K`` = median σ_n/σ_v (Janssen's
    K when the wall friction is fully mobilized) and ``wall_friction_mobilization`` = median
    |τ_w|/(μ_w σ_n) (1 in Janssen's slice equilibrium; None when μ_w = 0); None without cells.
    """
    ys, sn, tau = (np.asarray(walls[k], float) for k in ("y", "normal_stress", "shear_stress"))
    z = fill_height - ys
    zs, svs = np.asarray(z_slices, float), np.asarray(sigma_v, float)
    sel = (ys > y_bottom) & (z <= window)
    sv_at = np.interp(z[sel], zs, svs) if zs.size else np.zeros(0)
    ok = sv_at > 0.05 * svs.max() if svs.size else np.zeros(0, bool)
    if not ok.any():
        return {"wall_ratio_K": None, "wall_friction_mobilization": None}
    sn_ok, tau_ok = sn[sel][ok], tau[sel][ok]
    pressed = sn_ok > 0
    mobilization = (float(np.median(np.abs(tau_ok[pressed]) / (mu_w * sn_ok[pressed])))
                    if mu_w > 0 and pressed.any() else None)
    return {"wall_ratio_K": float(np.median(sn_ok / sv_at[ok])),
            "wall_friction_mobilization": mobilization}


def harris_density_prediction(k, nu_deg, geometry, *, discharge_note=None, fill_in_bin=True,
                              half_width=None, misfit=None):
    """(ρ̇/ρ of the Harris field (1/s), None) where the seed's field applies, else (None, why).

    The Harris seed ("A model for the flow of granular materials and its application to
    initial/boundary value problems", §2) gives ρ = ρ0 exp(−k t tan ν), ρ̇/ρ = −k tan ν
    (:func:`fenicsgran.analytic.harris_density_rate`), for the velocity (14)–(15) with
    k = k(t) > 0 (the wall faster than the centre line) in plane flow, between the vertical walls
    of the bin, in a material flowing (in yield) there.  No prediction:

    - ``geometry == "conical"``: the seed's model (flow rule (1)–(3), yield condition (6), the
      stress fields) is planar; the fit of (15) to the cone's meridian is kinematic only.
    - ``discharge_note`` (why the outlet has not discharged; None: it has): an arrested fill, or
      a run stopped before the discharge, has no flow whose k the fit could measure.
    - not ``fill_in_bin`` (the fill ends at or below the top of the converging section y_t): the
      seed's field lives between the vertical walls AC and BD (χ = −π/2 parallel to them).
    - k ≤ 0 (the centre line faster, or no shear): with v1 = 0 the flow rule (1)–(3) has the
      single solution θ = −π/2 − ν, with the dilatation ∂v2/∂x2 = k tan ν, so a k < 0 would
      compact a dilatant material (ν > 0) whatever the flow does; and the seed's stress fields
      take τ_χ < 0, which a positive rate of working gives for k > 0 only.
    - k not resolved: the shear contrast k ``half_width`` (m/s, across the half bin, x1 from 0 to
      B/2) at most the rms ``misfit`` of the fit (m/s): the fit cannot tell its shear from what
      it leaves unexplained.

    The keyword premises default to met (the closed form alone); the hopper passes them all.
    """
    reasons = []
    if geometry == "conical":
        reasons.append("the Harris seed's model is plane flow (the flow rule (1)-(3), the yield "
                       "condition (6) and the stress fields): in the conical hopper the fit of "
                       "(15) is a kinematic fit only")
    if discharge_note:
        reasons.append(discharge_note)
    if not fill_in_bin:
        reasons.append("the fill ends in the converging section (at or below its top y_t): the "
                       "seed's field (14)-(15) lives between the vertical walls of the bin "
                       "(χ = −π/2 parallel to them)")
    if not k > 0:
        reasons.append(f"the Harris field (14)-(15) needs k > 0 (the wall faster than the "
                       f"centre line), the fitted k = {k:.3g} 1/s is not: with v1 = 0 the flow "
                       f"rule gives the dilatation k tan ν, so for k < 0 -k tan ν would compact a "
                       f"dilatant (ν > 0) material whatever the flow does")
    elif half_width is not None and misfit is not None and not k * half_width > misfit:
        reasons.append(f"the fitted k = {k:.3g} 1/s is not resolved: its shear contrast across "
                       f"the half bin, k B/2 = {k * half_width:.3g} m/s, is not above the fit's "
                       f"rms misfit {misfit:.3g} m/s")
    if reasons:
        return None, "; ".join(reasons) + ", so no density rate is predicted"
    return analytic.harris_density_rate(k, nu_deg), None


class Hopper(SolidProblem):
    """The hopper problem (see the module docstring)."""

    displacement_dim = 2

    def __init__(self, cfg, comm, material):
        from geometries import create_mesh, hopper as geo

        super().__init__(cfg, comm, material)
        self.geo = geo
        m, ld = cfg.mesh, cfg.loading
        self.formulation = "plane_strain" if m.geometry == "plane" else "axisymmetric"
        self.mesh, self.cell_tags, self.facet_tags = create_mesh(
            geo.hopper_fill, comm=comm, gdim=2, bin_width=m.bin_width, outlet_width=m.outlet_width,
            half_angle_deg=m.half_angle_deg, fill_height=m.fill_height, mesh_size=m.size,
            outlet_size=m.outlet_size)
        self.degree, self.quadrature_degree = m.degree, m.quadrature_degree
        self.ds = ufl.Measure("ds", domain=self.mesh, subdomain_data=self.facet_tags,
                              metadata={"quadrature_degree": 2 * m.degree + 1})
        self.g_now = fem.Constant(self.mesh, PETSc.ScalarType(0.0))     # gravity of the ramp, m/s²
        self.gate = fem.Constant(self.mesh, PETSc.ScalarType(1.0))      # 1: outlet closed
        self.dynamic = fem.Constant(self.mesh, PETSc.ScalarType(0.0))   # 1: inertia on
        self.v_eps = fem.Constant(self.mesh, PETSc.ScalarType(ld.wall_slip_regularization))  # m/s
        self.t_open = ld.fill_time + ld.settle_time
        self.theta_w = math.radians(m.half_angle_deg)
        self.rows = []
        self.filled = None        # records at the end of filling
        self.wall_max = 0.0
        self.stage = "filling"

    # --- physics ----------------------------------------------------------
    @property
    def rho0(self) -> float:
        """ρ0 of the model, or ``loading.bulk_density`` for models without a density (kg/m³)."""
        return self.material.reference_density or self.cfg.loading.bulk_density

    def _walls(self):
        """The converging and the bin wall with the material's unit outward normals."""
        g, tw = self.geo, self.theta_w
        return [contact.Wall(g.HOPPER_WALL, (math.cos(tw), -math.sin(tw))),
                contact.Wall(g.BIN_WALL, (1.0, 0.0))]

    def dirichlet(self, V):
        """u_x = 0 (u_r = 0) on the axis; u = 0 on rough walls."""
        g, fdim = self.geo, 1
        V0 = V.sub(0).collapse()[0]
        axis = fem.locate_dofs_topological((V.sub(0), V0), fdim, self.facet_tags.find(g.AXIS))
        bcs = [fem.dirichletbc(fem.Function(V0), axis, V.sub(0))]
        if self.cfg.loading.wall == "rough":
            walls = np.concatenate([self.facet_tags.find(g.HOPPER_WALL),
                                    self.facet_tags.find(g.BIN_WALL)])
            dofs = fem.locate_dofs_topological(V, fdim, walls)
            bcs.append(fem.dirichletbc(fem.Function(V), dofs))
        return bcs

    def _area_weight(self):
        """Reference area element per unit facet length: 1 (plane) or 2πR (conical)."""
        return VOLUME_WEIGHTS[self.formulation](self.mesh)

    def external_work(self, v):
        """Gravity ρ0 g(t) (0, −1) per unit reference volume."""
        dx = ufl.dx(domain=self.mesh, metadata={"quadrature_degree": 2 * self.degree})
        return -self.rho0 * self.g_now * v[1] * VOLUME_WEIGHTS[self.formulation](self.mesh) * dx

    def extra_residual(self, sim, v):
        """Inertia (switched by ``self.dynamic``), the outlet gate, wall penalty and friction."""
        ld, g = self.cfg.loading, self.geo
        self.v_prev = fem.Function(sim.V, name="velocity_prev")
        w = self._area_weight()
        self.k_n = contact.penalty_stiffness(ld.wall_penalty, self.material.wave_modulus, self.mesh)
        form = forms.inertia_residual(sim, self.rho0, self.v_prev, v, self.dynamic)
        # gate: a smooth support u_y = 0 (penalty), removed when the outlet opens
        form += self.gate * self.k_n * sim.u[1] * v[1] * w * self.ds(g.OUTLET)
        if ld.wall != "rough":
            mu_w = math.tan(math.radians(ld.wall_friction_deg)) if ld.wall == "frictional" else 0.0
            # the walls end at the outlet: material carried below it leaves them (the contact
            # fades out linearly over half an outlet element, so that Newton sees no jump)
            y_now = ufl.SpatialCoordinate(self.mesh)[1] + sim.u[1]
            fade = 0.5 * self.cfg.mesh.outlet_size
            on_wall = ufl.max_value(ufl.min_value(y_now / fade, 1.0), 0.0)
            for wall in self._walls():
                slip = ufl.dot(sim.u - sim.u_prev, wall.t) / sim.dt
                form += contact.penalty_wall_residual(wall, sim.u, slip, v, self.k_n, mu_w,
                                                      self.v_eps, w, self.ds, activity=on_wall)
        return form

    def output_fields(self, sim):
        """Density ρ0/det F (kg/m³) for every model (the Hencky-cone model has its own)."""
        F = ufl.Identity(3) + GRADIENTS[self.formulation](sim.u)
        return {"density": self.rho0 / ufl.det(F), "jacobian": ufl.det(F)}

    def breakpoints(self):
        """End of the gravity ramp, opening of the gate, end of the opening (s)."""
        ld = self.cfg.loading
        return ([ld.fill_time, self.t_open]
                + ([self.t_open + ld.opening_time] if ld.opening_time > 0 else []))

    def stage_dt(self, t):
        """Nominal step (s): the filling's, a fifth of the opening time, ``discharge_dt``."""
        ld = self.cfg.loading
        if t < self.t_open * (1 - 1e-12):
            return ld.fill_time / ld.fill_steps
        if t < (self.t_open + ld.opening_time) * (1 - 1e-12):
            return min(ld.discharge_dt, ld.opening_time / 5)
        return ld.discharge_dt

    def time_span(self):
        """(end of filling + ``discharge_max_time``, the filling's step), s."""
        ld = self.cfg.loading
        return self.t_open + ld.discharge_max_time, ld.fill_time / ld.fill_steps

    def set_load(self, t):
        """Gravity of the ramp, the gate's support, inertia and the wall-slip regularization."""
        ld = self.cfg.loading
        self.g_now.value = ld.gravity * min(t / ld.fill_time, 1.0)
        opened = t > self.t_open * (1 + 1e-12)
        # the gate's support decays over the opening time (geometric, from 1 to 1e-6, then 0)
        if not opened:
            self.gate.value = 1.0
        elif ld.opening_time > 0 and t < self.t_open + ld.opening_time:
            self.gate.value = 1e-6 ** ((t - self.t_open) / ld.opening_time)
        else:
            self.gate.value = 0.0
        self.dynamic.value = 1.0 if (opened or self.cfg.loading.dynamic_filling) else 0.0
        self.v_eps.value = (ld.discharge_slip_regularization if opened
                            else ld.wall_slip_regularization)

    # --- observables ------------------------------------------------------
    def start(self, sim):
        """Observables' geometry: outlet centre dof, wall cells, slices, regions (collective)."""
        m, g = self.cfg.mesh, self.geo
        mesh = self.mesh
        self.D = m.outlet_width
        V = sim.V
        Vy, self._map_y = V.sub(1).collapse()
        Vx, self._map_x = V.sub(0).collapse()
        self._n_owned = Vy.dofmap.index_map.size_local
        X = Vy.tabulate_dof_coordinates()[: self._n_owned, :2]
        self._X = X
        self._centre = np.nonzero(np.isclose(X[:, 0], 0.0) & np.isclose(X[:, 1], 0.0))[0]
        self._v = fem.Function(V, name="velocity")
        # outlet flux through the material outlet surface (Nanson): ρ0 times it is the mass
        # rate; the plane mesh is the half section x ≥ 0, so ×2 for the whole hopper (the
        # conical 2πR already covers the ring)
        F = ufl.Identity(3) + GRADIENTS[self.formulation](sim.u)
        v3 = ufl.as_vector([self._v[0], self._v[1], 0.0])
        N = ufl.as_vector([0.0, -1.0, 0.0])
        halves = 2.0 if self.formulation == "plane_strain" else 1.0
        flux = (halves * ufl.dot(v3, ufl.dot(ufl.inv(F).T, N)) * self._area_weight()
                * self.ds(g.OUTLET))
        self._volume_rate = fem.form(flux)
        # energy of the meshed domain (J per metre of thickness of the half section in plane
        # flow, J of the whole cone): kinetic ½ρ0|v|², and the power of the ramped gravity
        # ρ0 g(t) (−v_y), integrated over the steps in observe (W = Σ g_n ∫ρ0 (−Δu_y) dV)
        wv = VOLUME_WEIGHTS[self.formulation](mesh)
        dxe = ufl.dx(domain=mesh, metadata={"quadrature_degree": 2 * self.degree})
        self._kinetic = fem.form(0.5 * self.rho0 * ufl.dot(self._v, self._v) * wv * dxe)
        self._gravity_power = fem.form(-self.rho0 * self.g_now * self._v[1] * wv * dxe)
        self._gravity_work = 0.0
        # quadrature points of the owned cells: reference position and volume weight
        xq = sim.qp.evaluate(ufl.SpatialCoordinate(mesh))[:, :2]
        area = sim.qp.point_volumes()
        if self.formulation == "axisymmetric":
            area = area * 2 * math.pi * xq[:, 0]
        self._xq, self._wq = xq, area
        self._speed_expr = fem.Expression(ufl.sqrt(ufl.dot(self._v, self._v)), sim.qp.points)
        self._nqp = sim.qp.nqp
        # cells along the walls: cell index, normal, height
        tdim = mesh.topology.dim
        mesh.topology.create_connectivity(tdim - 1, tdim)
        f2c = mesh.topology.connectivity(tdim - 1, tdim)
        n_cells = sim.qp.n_owned
        cell_y = xq[:, 1].reshape(-1, self._nqp).mean(axis=1)
        self._cell_x = xq[:, 0].reshape(-1, self._nqp).mean(axis=1)
        self._cell_y = cell_y
        self._cell_w = area.reshape(-1, self._nqp).sum(axis=1)
        wall_cells = []
        for wall in self._walls():
            tag, normal = wall.tag, wall.normal
            for f in self.facet_tags.find(tag):
                c = f2c.links(f)[0]
                if c < n_cells:
                    wall_cells.append((c, normal[0], normal[1]))
        self._wall = np.array(wall_cells, dtype=float).reshape(-1, 3)
        yt = m.transition_height
        # upper bin (the Harris near-surface region): the top half of the bin fill
        y_low = (max(yt, m.fill_height - 0.5 * (m.fill_height - yt)) if m.fill_height > yt
                 else 0.5 * m.fill_height)
        self._upper_nodes = np.nonzero(X[:, 1] >= y_low)[0]
        self._upper_q = np.nonzero(xq[:, 1] >= y_low)[0]
        self._density_prev = None
        self._top_nodes = None
        top_f = self.facet_tags.find(g.TOP)
        top_dofs = fem.locate_dofs_topological(Vy, 1, top_f)
        self._top_nodes = top_dofs[top_dofs < self._n_owned]
        out_dofs = fem.locate_dofs_topological(Vy, 1, self.facet_tags.find(g.OUTLET))
        self._outlet_nodes = out_dofs[out_dofs < self._n_owned]
        self._jac_min = 1.0         # the smallest det F of the run so far
        self._axis_nodes = np.nonzero(np.isclose(X[:, 0], 0.0))[0]

    def _cell_stress(self, sim):
        """Cell averages of the committed stress of the owned cells, (cells, 3, 3) Pa."""
        s = sim.qp.owned("stress").reshape(-1, self._nqp, 3, 3)
        wq = self._wq.reshape(-1, self._nqp)
        return np.einsum("cqij,cq->cij", s, wq) / wq.sum(axis=1)[:, None, None]

    def _wall_stresses(self, cell_stress):
        """Wall-normal stress (compression positive) and shear along the walls, gathered, sorted."""
        if self._wall.size:
            c = self._wall[:, 0].astype(int)
            n = self._wall[:, 1:3]
            t = np.stack([-n[:, 1], n[:, 0]], axis=1)
            s = cell_stress[c][:, :2, :2]
            sn = -np.einsum("fi,fij,fj->f", n, s, n)
            tau = np.einsum("fi,fij,fj->f", t, s, n)
            y = self._cell_y[c]
        else:
            sn = tau = y = np.zeros(0)
        ys, sns, taus = (np.concatenate(self.comm.allgather(a)) for a in (y, sn, tau))
        order = np.argsort(ys)
        return {"y": ys[order].tolist(), "normal_stress": sns[order].tolist(),
                "shear_stress": taus[order].tolist()}

    def _outlet_centre_uy(self, sim):
        local = sim.u.x.array[self._map_y][self._centre] if self._centre.size else np.zeros(0)
        val = float(local[0]) if local.size else -np.inf
        return self.comm.allreduce(val, op=MPI.MAX)

    def observe(self, sim):
        """History row: stage, gravity (m/s²), outlet displacement (m) and speed (m/s), discharge
        rates, moving fraction, largest wall normal stress (Pa) and smallest det F of the step,
        kinetic energy and the work of the ramped gravity since the start (J per metre of the
        half section in plane flow, J of the cone).

        The work is Σ g_n ∫ ρ0 (−Δu_y) dV over the steps, with the gravity g_n the step was
        solved for: the load of the backward-Euler step, so that the kinetic energy is at most
        the work (the rest is dissipated or stored).
        """
        t = sim.t
        v = sim.step_velocity(self._v.x.array)
        if t > self.t_open * (1 + 1e-12):
            self.stage = "discharge"
        self.v_prev.x.array[:] = v if self.dynamic.value else 0.0
        u_c = self._outlet_centre_uy(sim)
        vy = v[self._map_y][: self._n_owned]
        v_c = self.comm.allreduce(float(vy[self._centre][0]) if self._centre.size else -np.inf,
                                  op=MPI.MAX)
        q_vol = self.comm.allreduce(fem.assemble_scalar(self._volume_rate), op=MPI.SUM)
        jac = sim.qp.owned("jacobian").ravel()
        jac_step = self.comm.allreduce(float(jac.min()) if jac.size else np.inf, op=MPI.MIN)
        self._jac_min = min(self._jac_min, jac_step)
        if sim.dt_prev:
            self._gravity_work += sim.dt_prev * self.comm.allreduce(
                fem.assemble_scalar(self._gravity_power), op=MPI.SUM)
        cs = self._cell_stress(sim)
        walls = self._wall_stresses(cs)
        wmax = max(walls["normal_stress"]) if walls["normal_stress"] else 0.0
        self.wall_max = max(self.wall_max, wmax)
        moving = self._moving_fraction(sim, v)
        row = {"stage": self.stage, "gravity": float(self.g_now.value),
               "outlet_displacement": -u_c, "outlet_speed": -v_c,
               "discharge_volume_rate": q_vol, "discharge_rate": self.rho0 * q_vol,
               "moving_fraction": moving, "wall_normal_stress_max": wmax,
               "min_jacobian": jac_step,
               "kinetic_energy": self.comm.allreduce(fem.assemble_scalar(self._kinetic),
                                                     op=MPI.SUM),
               "gravity_work": self._gravity_work}
        self._cs, self._walls_now, self._row = cs, walls, row
        if self.filled is None and abs(t - self.t_open) <= 1e-9 * self.t_open:
            self.filled = {"walls": walls, "profile": self._vertical_profile(sim)}
        self._harris_state(sim)
        self.rows.append(row)
        return row

    @property
    def speed_floor(self) -> float:
        """The moving rule's absolute floor, :data:`MOVING_SPEED_FLOOR` √(g D) (m/s)."""
        return MOVING_SPEED_FLOOR * math.sqrt(self.cfg.loading.gravity * self.cfg.mesh.outlet_width)

    def _moving_fraction(self, sim, v):
        """Reference-volume fraction of the fill that moves — mass flow moves everywhere, funnel
        flow has dead zones.  A quadrature point moves when its speed exceeds both
        ``moving_threshold`` × the centre-line speed at the same (reference) height and the
        absolute floor :attr:`speed_floor` (so an arrested fill's creep is no flow)."""
        speed_q = compat.eval_expression(self._speed_expr, self.mesh,
                                         sim.qp.cells[: sim.qp.n_owned]).ravel()
        vx = v[self._map_x][: self._n_owned]
        vy = v[self._map_y][: self._n_owned]
        ax = self._axis_nodes
        y_axis, s_axis = (np.concatenate(self.comm.allgather(a))
                          for a in (self._X[ax, 1], np.hypot(vx[ax], vy[ax])))
        order = np.argsort(y_axis)
        centre = np.interp(self._xq[:, 1], y_axis[order], s_axis[order])
        fast = ((speed_q > self.cfg.loading.moving_threshold * centre)
                & (speed_q > self.speed_floor))
        moving = self.comm.allreduce(float(np.sum(self._wq[fast & (centre > 0)])), op=MPI.SUM)
        total = self.comm.allreduce(float(self._wq.sum()), op=MPI.SUM)
        return moving / total

    def _harris_state(self, sim):
        """Density rate ρ̇/ρ at the quadrature points of the upper bin (owned), 1/s."""
        rho = sim.qp.owned("density").ravel()
        if self._density_prev is not None and sim.dt_prev:
            self._density_rate = (rho - self._density_prev) / (sim.dt_prev * rho)
        self._density_prev = rho.copy()

    def progress(self, row):
        """Log text: stage, gravity, outlet u and v, Q, moving fraction, wall stress, det F."""
        return (f"{row['stage']:9s} g {row['gravity']:.3g}  outlet u "
                f"{row['outlet_displacement']:.3e} m v {row['outlet_speed']:.3e} m/s  Q "
                f"{row['discharge_rate']:.4g}  moving {row['moving_fraction']:.2f}  wall p "
                f"{row['wall_normal_stress_max']:.4g} Pa  detF {row['min_jacobian']:.3f}")

    def finished(self, sim):
        """Stop the discharge when the outlet has moved ``discharge_distance`` D or det F is low."""
        ld = self.cfg.loading
        if self.stage != "discharge":
            return None
        row = self._row
        if row["outlet_displacement"] >= ld.discharge_distance * self.D:
            return f"the outlet centre has moved {ld.discharge_distance:g} D"
        if row["min_jacobian"] < ld.min_jacobian:
            return f"mesh quality limit: det F = {row['min_jacobian']:.3f} < {ld.min_jacobian:g}"
        return None

    # --- filling: vertical stress in the bin ------------------------------
    def _vertical_profile(self, sim):
        """Slice averages of σ_v = −σ_yy over the bin by reference depth; hydrostatic and Janssen.

        The bin is the fill above y_t + h (None when there is none, H_f ≤ y_t + h); its depth
        H_f − y_t − h is cut into ``slices`` equal slices.  Quadrature points are binned by their
        reference depth z = H_f − Y and the slice's σ_v, σ_h = −σ_xx and z are averaged with the
        same (reference volume) weights, so a stress linear in depth is reproduced exactly.
        ``hydrostatic_max_rel_error`` is max |σ_v/(ρ0 g z) − 1| over the slices of the
        :data:`JANSSEN_WINDOW`: the error for smooth walls, the departure from ρ0 g z (the wall's
        share of the weight) for rough and frictional ones.  ``janssen`` (frictional walls only):
        the fit over the same slices and the wall's ratios, or None with a ``janssen_note`` when
        fewer than 3 slices of the window hold quadrature points.
        """
        m, ld = self.cfg.mesh, self.cfg.loading
        sig = sim.qp.owned("stress")
        sel = self._xq[:, 1] > m.transition_height + m.size
        z = m.fill_height - self._xq[sel, 1]
        sv, sh, w = -sig[sel, 1, 1], -sig[sel, 0, 0], self._wq[sel]
        z, sv, sh, w = (np.concatenate(self.comm.allgather(a)) for a in (z, sv, sh, w))
        if z.size == 0:
            return None
        depth = m.fill_height - m.transition_height - m.size
        edges = np.linspace(0.0, depth, ld.slices + 1)
        idx = np.clip(np.digitize(z, edges) - 1, 0, ld.slices - 1)
        zs, svs, shs = [], [], []
        for k in range(ld.slices):
            sel = idx == k
            if sel.sum() == 0:
                continue
            ww = w[sel]
            zs.append(float(np.sum(ww * z[sel]) / ww.sum()))
            svs.append(float(np.sum(ww * sv[sel]) / ww.sum()))
            shs.append(float(np.sum(ww * sh[sel]) / ww.sum()))
        zs, svs, shs = np.array(zs), np.array(svs), np.array(shs)
        hydro = self.rho0 * ld.gravity * zs
        out = {"depth": zs.tolist(), "vertical_stress": svs.tolist(),
               "horizontal_stress": shs.tolist(),
               "hydrostatic": hydro.tolist()}
        # the slices of the upper 3/4 of the bin (the lowest feels the converging section); the
        # same depth window for the fit and for the wall's measured ratios
        window = JANSSEN_WINDOW * depth
        keep = zs <= window
        out["hydrostatic_max_rel_error"] = (float(np.max(np.abs(svs[keep] / hydro[keep] - 1)))
                                            if keep.any() else None)
        if ld.wall == "frictional" and keep.sum() < 3:
            out["janssen"] = None
            out["janssen_note"] = (f"{int(keep.sum())} slices hold quadrature points in the "
                                   f"window z <= {window:.3g} m (the Janssen fit needs 3)")
        elif ld.wall == "frictional":
            R_h = 0.5 * m.bin_width if self.formulation == "plane_strain" else 0.25 * m.bin_width
            mu_w = math.tan(math.radians(ld.wall_friction_deg))
            fit = analytic.janssen_fit(zs[keep], svs[keep], self.rho0 * ld.gravity, R_h, mu_w)
            fit.update(wall_janssen_ratios(self._wall_stresses(self._cell_stress(sim)), zs, svs,
                                           m.fill_height, m.transition_height + m.size, window,
                                           mu_w))
            out["janssen"] = fit
        return out

    # --- results ----------------------------------------------------------
    def results(self, sim) -> dict:
        """The summary's ``results`` (keys in the module docstring)."""
        m = self.cfg.mesh
        row = getattr(self, "_row", {})
        v = self._v.x.array
        ux = sim.u.x.array[self._map_x][: self._n_owned]
        uy = sim.u.x.array[self._map_y][: self._n_owned]
        vx = v[self._map_x][: self._n_owned]
        vy = v[self._map_y][: self._n_owned]
        X = self._X
        top = self._top_nodes
        xs, ys = (np.concatenate(self.comm.allgather(a))
                  for a in (X[top, 0] + ux[top], X[top, 1] + uy[top]))
        order = np.argsort(xs)
        out_n = self._outlet_nodes
        xo, vo = (np.concatenate(self.comm.allgather(a)) for a in (X[out_n, 0], vy[out_n]))
        oo = np.argsort(xo)
        discharge_note = self._discharge_note(sim, row)
        moving = row.get("moving_fraction") if discharge_note is None else None
        res = {
            "geometry": m.geometry, "wall": self.cfg.loading.wall,
            "half_angle_deg": m.half_angle_deg,
            "stop_reason": (sim.stop_reason
                            or ("time limit" if self.stage == "discharge" else "filling only")),
            "discharge_rate": row.get("discharge_rate"),
            "discharge_volume_rate": row.get("discharge_volume_rate"),
            "outlet_displacement": row.get("outlet_displacement"),
            "outlet_speed": row.get("outlet_speed"),
            "moving_fraction": moving,
            "flow_pattern": (None if moving is None else
                             "mass" if moving >= self.cfg.loading.mass_flow_fraction else "funnel"),
            "flow_pattern_note": discharge_note,
            "wall_normal_stress_max": self.wall_max,
            "min_jacobian": self._jac_min,
            "free_surface": {"x": xs[order].tolist(), "y": ys[order].tolist()},
            "outlet_velocity": {"x": xo[oo].tolist(), "v_y": vo[oo].tolist()},
            "wall_stresses_filled": self.filled["walls"] if self.filled else None,
            "wall_stresses_end": getattr(self, "_walls_now", None),
            "filling": self.filled["profile"] if self.filled else None,
        }
        res["harris"] = (self._harris_results(sim, ux, uy, vx, vy, discharge_note)
                         if self.stage == "discharge" else None)
        return res

    def _discharge_note(self, sim, row):
        """None when the outlet has discharged: its centre has moved ``discharge_distance`` D.
        Else why not (a string, the results' ``flow_pattern_note``): "no discharge" when the
        outlet centre is slower than :attr:`speed_floor` (an arch, or the fill held at the
        outlet), "stopped before the discharge" when it moves but the run stopped first (time
        limit, det F, a signal), or the run ended during the filling."""
        ld = self.cfg.loading
        stop = sim.stop_reason or ("time limit" if self.stage == "discharge" else "filling only")
        if self.stage != "discharge":
            return f"the run ended during the filling ({stop}): no discharge to classify"
        moved = row["outlet_displacement"]
        if moved >= ld.discharge_distance * self.D:
            return None
        where = (f"the outlet centre moved {moved / self.D:.3g} D of the "
                 f"loading.discharge_distance = {ld.discharge_distance:g} D")
        if not row["outlet_speed"] > self.speed_floor:
            return (f"no discharge: {where} and moves at {row['outlet_speed']:.3g} m/s (downward), "
                    f"not above the moving rule's floor {self.speed_floor:.3g} m/s (an arch, or "
                    f"the fill held at the outlet; {stop})")
        return f"stopped before the discharge ({stop}): {where}"

    def _harris_results(self, sim, ux, uy, vx, vy, discharge_note):
        """Fit the Harris linear dilatant shear (14)–(15) to the upper-bin velocities.

        The fit (:func:`fenicsgran.analytic.harris_fit`, ν the plane-strain dilatancy angle of
        the Nikolaevskii seed's (2.4) at ``dilatancy_parameter``, the volume mean Λ there; 0,
        ν = 0, for a model without Λ), the measured ``density_rate`` ρ̇/ρ (1/s, volume mean over
        the last step) and ``predicted_density_rate`` −k tan ν (1/s), None with a
        ``closed_form_note`` where the seed's field does not apply
        (:func:`harris_density_prediction`: the conical hopper, no discharge (``discharge_note``,
        :meth:`_discharge_note`), a fill ending in the converging section, k ≤ 0, or k not
        resolved against the fit's misfit).
        """
        sel = self._upper_nodes
        X = self._X
        x = np.concatenate(self.comm.allgather(X[sel, 0] + ux[sel]))
        y = np.concatenate(self.comm.allgather(X[sel, 1] + uy[sel]))
        v1 = np.concatenate(self.comm.allgather(vx[sel]))
        v2 = np.concatenate(self.comm.allgather(vy[sel]))
        dil = (sim.qp.owned("dilatancy").ravel()[self._upper_q]
               if "dilatancy" in sim.qp.functions else np.zeros(0))
        dil = np.concatenate(self.comm.allgather(dil))
        wq = np.concatenate(self.comm.allgather(self._wq[self._upper_q]))
        Lambda = float(np.sum(dil * wq) / wq.sum()) if dil.size else 0.0
        nu_deg = analytic.plane_strain_dilatancy_angle(Lambda)
        fit = analytic.harris_fit(x, y - self.cfg.mesh.fill_height, v1, v2, nu_deg)
        rate = getattr(self, "_density_rate", None)
        if rate is not None:
            r = rate[self._upper_q]
            num = self.comm.allreduce(float(np.sum(r * self._wq[self._upper_q])), op=MPI.SUM)
            den = self.comm.allreduce(float(np.sum(self._wq[self._upper_q])), op=MPI.SUM)
            fit["density_rate"] = num / den
        m = self.cfg.mesh
        misfit = (fit["rel_rms"] * float(np.sqrt(np.mean(v2**2)))
                  if fit["rel_rms"] is not None else 0.0)
        predicted, note = harris_density_prediction(
            fit["k"], nu_deg, m.geometry, discharge_note=discharge_note,
            fill_in_bin=m.fill_height > m.transition_height, half_width=0.5 * m.bin_width,
            misfit=misfit)
        fit["predicted_density_rate"] = predicted
        if note:
            fit["closed_form_note"] = note
        fit["dilatancy_parameter"] = Lambda
        return fit

    def plots(self, writer, results):
        """wall_stresses.png, outlet_velocity.png, vertical_stress.png; outlet_displacement.png,
        discharge_rate.png against the time since the gate opened, when it did (rank 0)."""
        from fenicsgran.plotting import Curve, Panel, panels
        normal, shear = [], []
        for key, label, style in (("wall_stresses_filled", "end of filling", "-"),
                                  ("wall_stresses_end", "end of run", "--")):
            ws = results.get(key)
            if ws:
                normal.append(Curve(np.array(ws["normal_stress"]) / 1e3, ws["y"], style, label))
                shear.append(Curve(np.array(ws["shear_stress"]) / 1e3, ws["y"], style, label))
        yt = self.cfg.mesh.transition_height
        panels(writer, "wall_stresses.png",
               [Panel(normal, "wall normal stress (kPa, compression +)",
                      "height above the outlet (m)",
                      hlines=(yt,)),
                Panel(shear, "wall shear stress τ (kPa, + up the wall)", hlines=(yt,),
                      legend=False)],
               suptitle=f"hopper walls ({results['wall']}, θ_w = {results['half_angle_deg']:g}°)"
                        ":\nstress of the wall cells (its concentration at the transition "
                        "corner also on a smooth wall)",
               figsize=(9.0, 4.0), sharey=True)
        ov = results["outlet_velocity"]
        panels(writer, "outlet_velocity.png",
               [Panel([Curve(ov["x"], -np.array(ov["v_y"]), "o-", options={"ms": 3})],
                      "distance from the centre line (m)", "downward velocity at the outlet (m/s)",
                      f"outlet velocity at t = {writer.rows[-1]['time']:.3g} s" if writer.rows
                      else "")],
               figsize=(5.0, 3.6))
        prof = results.get("filling")
        if prof:
            curves = [Curve(np.array(prof["vertical_stress"]) / 1e3, prof["depth"], "o",
                            "FE slice average"),
                      Curve(np.array(prof["hydrostatic"]) / 1e3, prof["depth"], "-",
                            "hydrostatic ρ0 g z")]
            jf = prof.get("janssen")
            if jf and jf["K"] is not None:
                z = np.linspace(0, max(prof["depth"]), 50)
                sv = analytic.janssen_vertical_stress(z, self.rho0 * self.cfg.loading.gravity,
                                                      jf["hydraulic_radius"], jf["mu_w"], jf["K"])
                curves.append(Curve(np.array(sv) / 1e3, z, "--", f"Janssen, K = {jf['K']:.3f}"))
            panels(writer, "vertical_stress.png",
                   [Panel(curves, "vertical stress σ_v (kPa)", "depth below the fill surface (m)",
                          invert_y=True)], figsize=(5.0, 4.0))
        discharge = [r for r in writer.rows if r["stage"] == "discharge"]
        if discharge:
            since = [r["time"] - self.t_open for r in discharge]
            rate_unit = ("kg/(s·m), whole plane hopper" if self.cfg.mesh.geometry == "plane"
                         else "kg/s")
            for key, name, label, title in (
                    ("outlet_displacement", "outlet_displacement.png",
                     "outlet-centre displacement (m)", "discharge"),
                    ("discharge_rate", "discharge_rate.png", f"discharge rate ({rate_unit})",
                     "outflow through the outlet")):
                panels(writer, name,
                       [Panel([Curve(since, [r[key] for r in discharge], "-",
                                     options={"lw": 1.5})],
                              "time since the gate opened (s)", label, title, legend=False)])


SPEC = ProblemSpec(
    name="hopper", problem=Hopper,
    description="hopper: filling under gravity, then the onset of discharge (plane or conical)",
    mesh_config=HopperMesh, loading_config=HopperLoading,
    models=("hencky_cone", "nikolaevskii"), default_model="hencky_cone",
    material_defaults={"hencky_cone": {"eta": 20.0}, "nikolaevskii": {"viscosity": 20.0}},
    # the discharge crosses the cone's kinks at many points: one secant step of the cp line
    # search stalls at a kink for many iterations, three halve the Newton iterations
    solver_defaults={"linesearch_max_it": 3})
