"""Hopper in developed flow: the steady discharge on a fixed (Eulerian) mesh of bin + hopper.

The bin (width B, walls ``bin_height`` tall) over a converging section of
half-angle θ_w ending in the outlet D at y = 0 (:mod:`geometries.hopper`);
``geometry = "plane"`` is the half wedge (mirror symmetry x = 0, rates per
unit thickness), ``"conical"`` the meridian (r ≥ 0).  Material enters through
the top (traction free, or ``loading.top_pressure``) and leaves through the
traction-free outlet; walls ``rough`` (v = 0), ``smooth`` (v·n = 0) or
``frictional`` (v·n = 0, regularized Coulomb t_t = −tan φ_w p_w v_t/√(v_t² + v_ε²), v_ε
continued with δ down to ``loading.wall_slip_regularization``).
The model enters by its flowing limit (:meth:`~fenicsgran.materials.base.Material.flowing_limit`),
solved by :mod:`fenicsgran.flow`.  Derivation, checks and figures: docs/hopper_flow.md.

``results``: ``discharge_rate`` (kg/s per metre of the whole plane hopper, kg/s conical),
``discharge_volume_rate`` (m²/s, m³/s), ``beverloo_coefficient`` C = Q/(ρ√g D^{3/2})
(plane) or Q/(ρ√g D^{5/2}) (conical), ``effective_friction_angle_deg`` δ (sin δ = (σ1 −
σ3)/(σ1 + σ3), compression positive, median over the developed flow), ``flow_pattern``
(``funnel`` when the converging wall is stagnant over ≥ ``loading.dead_wall_fraction`` of
its length), ``moving_fraction``, ``dead_zone_fraction`` (volume fractions; a point is stagnant
below ``loading.stagnant_fraction`` of the mean speed Q_v/A(y) through its horizontal
cross-section: not of the outlet's, which in a cone is (B/D)² times the bin's),
``wall_stresses`` (y, normal and shear stress, Pa, compression positive),
``jenike_half_angle_deg`` (mass-flow boundary for δ and φ_w: conical closed form, plane-flow
chart at δ = 40°; ``jenike_note`` says why it is null), ``radial_flow`` (fitted exponent of
v_r ∝ r^k in the converging section),
``centre_line_velocity``, ``outlet_velocity`` (m/s), ``steady``, ``discharge_arrested`` (no
flow: Q scales as δ^s with s ≥ 0.8 over the last halving of δ, the creep of a rigid arch; then
``steady`` is false, the rate is the regularization's, and ``flow_pattern`` is null with
``flow_pattern_note`` saying why; the note is null otherwise), ``regularization``,
``ellipticity`` (volume fractions where the steady equations have lost ellipticity, of the
domain and of the flowing points γ̇ > 10 δ: :func:`fenicsgran.flow.ellipticity_margin`); with
them ``geometry``,
``wall``, ``half_angle_deg``, ``outlet_width``, ``density`` (kg/m³), ``flowing_law``,
``effective_friction`` (δ's ``lode_parameter`` b = (σ2 − σ3)/(σ1 − σ3), ``points``,
``definition``), ``hopper_wall_dead_fraction`` (stagnant part of the converging wall's
length), ``hopper_wall_dead_heights`` ([y_min, y_max] of it, m) and ``stagnant_rule``.  When
no continuation step converged, the keys read from the flow field are null.
"""

from __future__ import annotations

import logging
import math
from dataclasses import dataclass

import numpy as np
import ufl
from dolfinx import fem
from mpi4py import MPI

from fenicsgran import analytic, compat
from fenicsgran.contact import FRICTIONAL_WALL
from fenicsgran.problems.base import FlowProblem
from fenicsgran.problems.spec import ProblemSpec
from fenicsgran.schema import POSITIVE, bounds, require


PROFILE_INSET = 1e-6
"""Distance of the profiles' sample lines from the axis, the outlet and the top, in units of
the bin width (the wall lines are sampled as far inside)."""

log = logging.getLogger(__name__)


@dataclass
class HopperFlowMesh:
    """``[mesh]``: the hopper (m) filled to the top of the bin, and its discretization."""

    geometry: str = bounds(
        choices=("plane", "conical"),
        default="plane",
        doc="plane-flow wedge hopper (half section) or conical hopper (meridian)",
    )
    bin_width: float = bounds(0.0, lo_open=True, default=0.4, doc="B, m (diameter when conical)")
    bin_height: float = bounds(
        0.0,
        lo_open=True,
        default=0.6,
        doc="height of the vertical walls above the converging section, m",
    )
    half_angle_deg: float = bounds(
        0.0,
        89.0,
        lo_open=True,
        default=20.0,
        doc="θ_w, half-angle of the converging walls to the vertical, deg",
    )
    outlet_width: float = bounds(
        0.0, lo_open=True, default=0.08, doc="D, m (diameter when conical)"
    )
    size: float = bounds(0.0, lo_open=True, default=0.012, doc="element size in the bin, m")
    outlet_size: float = bounds(
        0.0,
        lo_open=True,
        default=0.004,
        doc="element size at the outlet, m (≤ D/16 for Q within 1 %)",
    )
    quadrature_degree: int = bounds(2, 8, default=5)

    @property
    def transition_height(self) -> float:
        """y_t, the top of the converging section above the outlet (m)."""
        from geometries import hopper as geo

        return geo.transition_height(self.bin_width, self.outlet_width, self.half_angle_deg)

    @property
    def height(self) -> float:
        """The top of the domain (the fed surface) above the outlet, y_t + bin height (m)."""
        return self.transition_height + self.bin_height

    def validate(self):
        """Require D < B and element sizes that fit the bin and the outlet."""
        require(
            self.outlet_width < self.bin_width,
            f"mesh.outlet_width = {self.outlet_width!r} is outside the allowed range "
            f"(0, bin_width = {self.bin_width!r})",
        )
        require(
            self.size <= 0.25 * self.bin_width,
            f"mesh.size = {self.size!r} is outside the allowed range "
            f"(0, {0.25 * self.bin_width:g}]",
        )
        require(
            self.outlet_size <= 0.5 * self.outlet_width,
            f"mesh.outlet_size = {self.outlet_size!r} is outside the allowed range "
            f"(0, {0.5 * self.outlet_width:g}]",
        )
        require(
            self.bin_height >= self.size,
            f"mesh.bin_height = {self.bin_height!r} is below one element size ({self.size:g})",
        )


@dataclass
class HopperFlowLoading:
    """``[loading]``: gravity, walls, the regularization and its continuation, the diagnostics."""

    gravity: float = bounds(0.0, lo_open=True, default=9.81, doc="g, m/s²")
    bulk_density: float = bounds(
        0.0,
        lo_open=True,
        default=1600.0,
        doc="ρ of the flowing material for models without a density, kg/m³",
    )
    wall: str = bounds(choices=("rough", "smooth", "frictional"), default="rough")
    wall_friction_deg: float = bounds(0.0, 60.0, default=20.0, doc="φ_w of a frictional wall, deg",
                                      only_for=FRICTIONAL_WALL)
    wall_slip_regularization: float = bounds(
        0.0,
        lo_open=True,
        default=1e-6,
        doc="v_ε of the regularized wall friction at the target δ, m/s (continued with δ, "
        "v_ε δ/δ_target; a sticking wall creeps at ~v_ε, far below the stagnant rule's speed)",
        only_for=FRICTIONAL_WALL,
    )
    wall_penalty: float = bounds(
        1.0,
        1e9,
        default=1e4,
        doc="β √(gD)/(ρ g H) of the normal-velocity penalty v·n = 0 on the "
        "converging wall (the wall leaks ~1/wall_penalty of √(gD))",
        only_for={"wall": ("smooth", "frictional")},
    )
    top_pressure: float = bounds(0.0, default=0.0, doc="overburden on the fed top surface, Pa")
    regularization: float = bounds(
        0.0, lo_open=True, default=0.01,
        doc="δ of the rigid zones, 1/s (γ̇ → √(γ̇² + δ²), γ̇ = √(2 D:D))",
    )
    start_regularization: float = bounds(
        0.0,
        lo_open=True,
        default=1.0,
        doc="δ0 of the continuation, in units of √(g/D) (below 1 the cold start lies nearer "
        "the flowing state than the creep regime; docs/hopper_flow.md)",
    )
    viscosity_start: float = bounds(
        0.0,
        lo_open=True,
        default=5.0,
        doc="Stokes viscosity of the cold start, Pa·s (continued down to the model's with δ; "
        "δ waits at twice its target until η has arrived)",
    )
    continuation_ratio: float = bounds(
        0.0,
        1.0,
        lo_open=True,
        hi_open=True,
        default=0.5,
        doc="factor on δ and η per continuation step",
    )
    max_continuation_ratio: float = bounds(
        0.0,
        1.0,
        lo_open=True,
        hi_open=True,
        default=0.9,
        doc="the cut-back ratio above which pseudo-time is tried",
    )
    pseudo_time_step: float = bounds(
        0.0,
        lo_open=True,
        default=1e-3,
        doc="first backward-Euler step of a cold start from rest, s",
    )
    pseudo_time_restart: float = bounds(
        0.0,
        lo_open=True,
        default=1.0,
        doc="first pseudo-time step of a fall-back during the continuation, s",
    )
    pseudo_time_steady: float = bounds(
        0.0,
        lo_open=True,
        default=10.0,
        doc="pseudo-time step from which the steady solve is tried, s",
    )
    pseudo_time_max_steps: int = bounds(
        1, 1000, default=40, doc="pseudo-time steps of a cold start"
    )
    picard_iterations: int = bounds(
        0, 1000, default=20,
        doc="frozen-viscosity (Picard) iterations tried, then Newton, when a continuation step's "
        "Newton solve fails (0: none)")
    pseudo_time_fallback_steps: int = bounds(
        0,
        1000,
        default=3,
        doc="pseudo-time steps tried when the continuation's smallest step fails (it rarely helps "
        "at small δ: ρ/Δt is small beside η_eff/h² in the rigid zones)",
    )
    pressure_smoothing: float = bounds(
        0.0, lo_open=True, default=1.0, doc="width of the smooth ⟨p + H⟩₊, Pa"
    )
    nonlocal_length: float = bounds(
        0.0,
        default=0.0,
        doc="ℓ, m: the yield stress takes the non-local pressure p̃ − ℓ²∇²p̃ = p instead of p "
        "(0: the local law; a few grain diameters; docs/hopper_flow.md)",
    )
    nonlocal_wall: str = bounds(
        choices=("no_flux", "local"),
        default="no_flux",
        doc="the non-local pressure at the walls: ∂p̃/∂n = 0 (no_flux) or p̃ = p (local); at "
        "rough-frictional walls it moves the mass/funnel boundary (docs/hopper_flow.md)",
        only_for={"nonlocal_length": POSITIVE},
    )
    steady_tolerance: float = bounds(
        0.0,
        1.0,
        lo_open=True,
        hi_open=True,
        default=0.01,
        doc="largest relative change of Q over the last halving of δ",
    )
    stagnant_fraction: float = bounds(
        0.0,
        1.0,
        lo_open=True,
        hi_open=True,
        default=0.01,
        doc="speed, relative to the mean speed through the point's horizontal "
            "cross-section (Q_v/A(y)), below which a point is stagnant",
    )
    dead_wall_fraction: float = bounds(
        0.0,
        1.0,
        lo_open=True,
        hi_open=True,
        default=0.05,
        doc="stagnant part of the converging wall's length from which the flow is funnel flow",
    )
    wall_samples: int = bounds(
        10, 100000, default=200, doc="points per wall of the wall-stress profiles"
    )


FIELD_RESULTS = (
    "effective_friction_angle_deg", "effective_friction", "ellipticity", "dead_zone_fraction",
    "moving_fraction", "hopper_wall_dead_fraction", "hopper_wall_dead_heights", "flow_pattern",
    "flow_pattern_note", "stagnant_rule", "wall_stresses", "jenike_half_angle_deg", "jenike_note",
    "radial_flow",
    "centre_line_velocity", "outlet_velocity",
)
"""``results`` keys read from the flow field (null when no continuation step converged)."""


def jenike_note(delta_deg, phi_w_deg: float, geometry: str) -> str | None:
    """Why :func:`jenike_half_angle` is None for δ and φ_w (deg), or None when it has a value."""
    if delta_deg is None:
        return "no effective friction angle δ was measured"
    if jenike_half_angle(delta_deg, phi_w_deg, geometry) is not None:
        return None
    if geometry == "conical":
        if phi_w_deg > delta_deg:
            return (f"φ_w = {phi_w_deg:.3g}° exceeds δ = {delta_deg:.3g}°: no mass flow at any "
                    f"half-angle")
        return f"δ = {delta_deg:.3g}° is below 19.5°, outside the conical formula's range"
    return (f"Jenike's plane-flow chart is read at δ = 40° ± 2° and φ_w = 10°–30° only "
            f"(δ = {delta_deg:.3g}°, φ_w = {phi_w_deg:.3g}°)")


def jenike_half_angle(delta_deg: float, phi_w_deg: float, geometry: str) -> float | None:
    """Jenike's mass-flow boundary (deg, to the vertical) for the effective friction angle δ and
    the wall friction angle φ_w: the conical closed form θc (None where φ_w > δ: no mass flow),
    or in plane flow his chart value at δ = 40° ± 2° (None for another δ)."""
    if geometry == "conical":
        return analytic.jenike_conical_half_angle(delta_deg, phi_w_deg)
    return analytic.jenike_plane_half_angle(delta_deg, phi_w_deg)


class HopperFlow(FlowProblem):
    """The developed hopper flow (see the module docstring)."""

    steady_monitor = "discharge_rate"

    def __init__(self, cfg, comm, material):
        from geometries import create_mesh, hopper as geo

        super().__init__(cfg, comm, material)
        self.geo = geo
        m = cfg.mesh
        self.formulation = "plane_strain" if m.geometry == "plane" else "axisymmetric"
        self.mesh, self.cell_tags, self.facet_tags = create_mesh(
            geo.hopper_fill,
            comm=comm,
            gdim=2,
            bin_width=m.bin_width,
            outlet_width=m.outlet_width,
            half_angle_deg=m.half_angle_deg,
            fill_height=m.height,
            mesh_size=m.size,
            outlet_size=m.outlet_size,
        )
        self.quadrature_degree = m.quadrature_degree
        self.theta_w = math.radians(m.half_angle_deg)
        self.D = m.outlet_width
        self.ds = ufl.Measure(
            "ds",
            domain=self.mesh,
            subdomain_data=self.facet_tags,
            metadata={"quadrature_degree": m.quadrature_degree},
        )

    # --- the flow's data ----------------------------------------------------
    def bulk_density(self) -> float:
        """ρ (kg/m³) when the model's flowing limit has none: ``loading.bulk_density``."""
        return self.cfg.loading.bulk_density

    def gravity_vector(self):
        """g = (0, −g), m/s²."""
        return fem.Constant(self.mesh, np.array([0.0, -self.cfg.loading.gravity], dtype=np.float64))

    def strain_rate_scale(self) -> float:
        """√(g/D), 1/s: the free-fall rate at the outlet (the start of the δ continuation)."""
        return math.sqrt(self.cfg.loading.gravity / self.D)

    def _weight(self):
        return ufl.SpatialCoordinate(self.mesh)[0] if self.formulation == "axisymmetric" else 1.0

    def velocity_dirichlet(self, W) -> list:
        """v_x = 0 on the axis and the vertical bin wall; v = 0 on rough walls."""
        g, fdim = self.geo, 1
        Vx, _ = W.sub(0).sub(0).collapse()
        V, _ = W.sub(0).collapse()

        def zero_x(tags):
            facets = np.concatenate([self.facet_tags.find(t) for t in tags])
            dofs = fem.locate_dofs_topological((W.sub(0).sub(0), Vx), fdim, facets)
            return fem.dirichletbc(fem.Function(Vx), dofs, W.sub(0).sub(0))

        if self.cfg.loading.wall == "rough":
            facets = np.concatenate([self.facet_tags.find(t) for t in (g.HOPPER_WALL, g.BIN_WALL)])
            dofs = fem.locate_dofs_topological((W.sub(0), V), fdim, facets)
            return [zero_x([g.AXIS]), fem.dirichletbc(fem.Function(V), dofs, W.sub(0))]
        return [zero_x([g.AXIS, g.BIN_WALL])]

    def local_pressure_facets(self) -> np.ndarray:
        """p̃ = p on the traction-free outlet and the fed top, and on the walls with
        ``loading.nonlocal_wall = "local"`` (else ∂p̃/∂n = 0 there)."""
        g = self.geo
        tags = [g.OUTLET, g.TOP]
        if self.cfg.loading.nonlocal_wall == "local":
            tags += [g.HOPPER_WALL, g.BIN_WALL]
        return np.concatenate([self.facet_tags.find(t) for t in tags])

    def boundary_residual(self, flow, v, p, wv, q):
        """The converging wall's v·n = 0 penalty, the walls' Coulomb friction, the overburden."""
        ld, g = self.cfg.loading, self.geo
        r = self._weight()
        form = None
        if (
            ld.top_pressure > 0.0
        ):  # σn = −p_top n on the top: −∫ p_top w·n = +∫ p_top w_y... (n = e_y)
            form = ld.top_pressure * wv[1] * r * self.ds(g.TOP)
        if ld.wall == "rough":
            return form
        n_hopper = ufl.as_vector([math.cos(self.theta_w), -math.sin(self.theta_w)])
        beta = (
            ld.wall_penalty
            * flow.density
            * ld.gravity
            * self.cfg.mesh.height
            / math.sqrt(ld.gravity * self.D)
        )
        self.penalty = beta
        penalty_pressure = beta * ufl.dot(v, n_hopper)  # the wall's normal reaction, Pa
        term = penalty_pressure * ufl.dot(wv, n_hopper) * r * self.ds(g.HOPPER_WALL)
        form = term if form is None else form + term
        if ld.wall == "frictional":
            from fenicsgran import contact

            mu_w = math.tan(math.radians(ld.wall_friction_deg))
            n_bin = ufl.as_vector([1.0, 0.0])
            for tag, n, p_w in (
                (g.HOPPER_WALL, n_hopper, penalty_pressure),
                (g.BIN_WALL, n_bin, -ufl.dot(n_bin, flow.stress(v, p) * n_bin)),
            ):
                t = ufl.as_vector([-n[1], n[0]])
                slip = ufl.dot(v, t)
                p_plus = 0.5 * (p_w + ufl.sqrt(p_w * p_w + ld.pressure_smoothing**2))
                traction = contact.coulomb_shear_traction(
                    mu_w, p_plus, slip, self.wall_slip_regularization(flow)
                )
                form = form - traction * ufl.dot(wv, t) * r * self.ds(tag)
        return form

    def wall_slip_per_regularization(self) -> float:
        """v_ε/δ (m): the wall friction's slip regularization v_ε is continued with δ,
        v_ε = ``loading.wall_slip_regularization`` · δ/δ_target, so that it reaches its target
        with δ and the steady state is that of the target v_ε.  A wall that should stick creeps
        at v_ε t/√((μ_w p_w)² − t²) under the shear traction t, so v_ε must lie far below the
        stagnant rule's speed, or the dead zones at the wall are classified as moving
        (docs/hopper_flow.md, *Mass or funnel flow*); from a large v_ε at the cold start the
        continuation reaches the small one in fewer Newton iterations than a fixed v_ε."""
        lc = self.cfg.loading
        return lc.wall_slip_regularization / lc.regularization

    def wall_slip_regularization(self, flow):
        """v_ε of the regularized wall friction at the continuation's δ (m/s, UFL)."""
        return self.wall_slip_per_regularization() * flow.regularization

    def output_fields(self, flow) -> dict:
        """None beyond the driver's (strain rate, effective viscosity, speed, stagnant)."""
        return {}

    # --- observables ------------------------------------------------------
    def _outlet_area(self) -> float:
        """Outlet area: D per unit thickness (plane, whole hopper) or πD²/4 (conical), m or m²."""
        return self.D if self.formulation == "plane_strain" else math.pi * self.D**2 / 4

    def start(self, flow):
        """Compile the outlet flux (collective)."""
        v = flow.v
        g = self.geo
        if self.formulation == "plane_strain":  # the half section: ×2 for the whole hopper
            flux = 2.0 * (-v[1]) * self.ds(g.OUTLET)
        else:
            r = ufl.SpatialCoordinate(self.mesh)[0]
            flux = 2 * math.pi * r * (-v[1]) * self.ds(g.OUTLET)
        self._flux = fem.form(flux)
        self._rho = flow.density
        self._flow = flow  # the plots sample its state

    def _sum(self, form) -> float:
        return self.comm.allreduce(fem.assemble_scalar(form), op=MPI.SUM)

    def volume_rate(self) -> float:
        """Outflow through the outlet, m²/s (plane, whole hopper) or m³/s (conical)."""
        return self._sum(self._flux)

    def cross_section_area(self, y):
        """The hopper's horizontal cross-section at height y above the outlet (m of the whole
        plane hopper per metre, m² of the cone): half width D/2 + y tan θ_w in the converging
        section, B/2 in the bin (y a UFL expression or a numpy array)."""
        m = self.cfg.mesh
        half = self.D / 2 + y * math.tan(self.theta_w)
        if isinstance(y, np.ndarray):
            half = np.minimum(half, m.bin_width / 2)
        else:
            half = ufl.min_value(half, m.bin_width / 2)
        return 2 * half if self.formulation == "plane_strain" else math.pi * half**2

    def beverloo(self, q_mass: float) -> float:
        """C = Q/(ρ √g D^{3/2}) (plane) or Q/(ρ √g D^{5/2}) (conical)."""
        k = 1.5 if self.formulation == "plane_strain" else 2.5
        return q_mass / (self._rho * math.sqrt(self.cfg.loading.gravity) * self.D**k)

    def observe(self, flow) -> dict:
        """Continuation row: Q (kg/s per m or kg/s), Q_v, C."""
        qv = self.volume_rate()
        return {
            "discharge_rate": self._rho * qv,
            "discharge_volume_rate": qv,
            "beverloo_coefficient": self.beverloo(self._rho * qv),
        }

    def progress(self, row) -> str:
        """Log text: Q and C."""
        return f"Q {row['discharge_rate']:.6g}  C {row['beverloo_coefficient']:.4f}"

    # --- results ----------------------------------------------------------
    def _wall_line(self, which: str, inset: float):
        """(points (n, 2), outward normal, heights y) along the converging or the bin wall,
        ``inset`` m inside the material."""
        m, n = self.cfg.mesh, self.cfg.loading.wall_samples
        yt = m.transition_height
        if which == "hopper":
            s = np.linspace(0.0, 1.0, n)
            x = 0.5 * m.outlet_width + s * 0.5 * (m.bin_width - m.outlet_width)
            y = s * yt
            normal = np.array([math.cos(self.theta_w), -math.sin(self.theta_w)])
        else:
            y = np.linspace(yt, m.height, n)
            x = np.full(n, 0.5 * m.bin_width)
            normal = np.array([1.0, 0.0])
        return np.stack([x, y], axis=1) - inset * normal, normal, y

    def _sampled(self, flow):
        """A DG1 field of (σxx, σxy, σyy, σθθ, p, η_eff, γ̇) and the velocity, for point sampling."""
        v, p = flow.v, flow.p
        with flow.hoop_rate_on_the_axis():   # DG1 points on the axis: v_r/r → ∂v_r/∂r there
            s = flow.stress(v, p)
            expr = ufl.as_vector(
                [
                    s[0, 0],
                    s[0, 1],
                    s[1, 1],
                    flow.hoop_stress(v, p),
                    p,
                    flow.effective_viscosity(v, p),
                    ufl.sqrt(flow.strain_rate_squared(v)),
                ]
            )
        S = compat.vector_space(self.mesh, 1, family="DG", dim=7)
        fields = fem.Function(S)
        compat.interpolate_expression(fields, expr)
        return fields, flow.nodal_fields()[0]

    def wall_stresses(self, flow, sampled) -> dict:
        """Normal stress (Pa, compression +) and the magnitude of the shear stress (Pa) along
        both walls."""
        stress, velocity = sampled
        inset = 1e-6 * self.cfg.mesh.bin_width
        out = {}
        for which in ("hopper", "bin"):
            pts, normal, y = self._wall_line(which, inset)
            s = compat.point_values(stress, pts)
            t = np.array([-normal[1], normal[0]])
            traction = np.stack(
                [
                    s[:, 0] * normal[0] + s[:, 1] * normal[1],
                    s[:, 1] * normal[0] + s[:, 2] * normal[1],
                ],
                axis=1,
            )
            out[which] = {
                "y": y.tolist(),
                "normal_stress": (-(traction @ normal)).tolist(),
                "shear_stress": np.abs(traction @ t).tolist(),
            }
        return out

    def wall_speed(self, sampled) -> dict:
        """Speed (m/s) along both walls: at the wall for slip walls, one bin element inside for
        rough walls (no slip: the wall itself never moves)."""
        _, velocity = sampled
        m = self.cfg.mesh
        inset = m.size if self.cfg.loading.wall == "rough" else 1e-6 * m.bin_width
        out = {}
        for which in ("hopper", "bin"):
            pts, _, y = self._wall_line(which, inset)
            out[which] = (y, np.linalg.norm(compat.point_values(velocity, pts), axis=1))
        return out

    def effective_friction(self, flow, sampled) -> dict:
        """sin δ = (σ1 − σ3)/(σ1 + σ3) (principal stresses compression positive, the hoop or
        out-of-plane one included) at the flowing quadrature points (γ̇ > 10 δ) away from the walls
        and the top (two bin elements) and above the outlet region (y > 2D) — the developed flow
        of bin and hopper; the median, and the Lode parameter b = (σ2 − σ3)/(σ1 − σ3)."""
        m = self.cfg.mesh
        x = flow.qp.evaluate(ufl.SpatialCoordinate(self.mesh))
        rate = flow.qp.owned("strain_rate").ravel()
        s = flow.stress(flow.v, flow.p)
        sig = flow.qp.evaluate(
            ufl.as_vector([s[0, 0], s[0, 1], s[1, 1], flow.hoop_stress(flow.v, flow.p)])
        )
        wall_x = np.minimum(
            0.5 * m.outlet_width + x[:, 1] * math.tan(self.theta_w), 0.5 * m.bin_width
        )
        keep = (
            (x[:, 1] > 2 * m.outlet_width)
            & (x[:, 1] < m.height - 2 * m.size)
            & (x[:, 0] < wall_x - 2 * m.size)
            & (rate > 10 * float(flow.regularization.value))   # the δ reached, not the target
        )
        sin_d, lode = [], []
        for sxx, sxy, syy, shh in sig[keep]:
            ev = np.linalg.eigvalsh(np.array([[sxx, sxy], [sxy, syy]]))
            s1, s2, s3 = np.sort(-np.array([ev[0], ev[1], shh]))[::-1]
            if s1 + s3 > 0 and s1 > s3:
                sin_d.append((s1 - s3) / (s1 + s3))
                lode.append((s2 - s3) / (s1 - s3))
        sin_d = np.concatenate(self.comm.allgather(np.array(sin_d)))
        lode = np.concatenate(self.comm.allgather(np.array(lode)))
        if not sin_d.size:
            return {"effective_friction_angle_deg": None, "lode_parameter": None, "points": 0}
        return {
            "effective_friction_angle_deg": float(np.degrees(np.arcsin(np.median(sin_d)))),
            "lode_parameter": float(np.median(lode)),
            "points": int(sin_d.size),
        }

    def stagnation(self, flow, wall_speed) -> dict:
        """Dead-zone volume fraction and the stagnant part of the converging wall.  The wall's
        fraction counts the samples inside the mesh only: a rough wall is sampled one bin
        element inside, which next to a narrow outlet can lie beyond the axis or the other
        wall (the sample is then NaN, neither stagnant nor moving)."""
        ld = self.cfg.loading
        w = flow.qp.point_volumes(self._weight())
        dead = flow.qp.owned("stagnant").ravel()
        total = self.comm.allreduce(float(w.sum()), op=MPI.SUM)
        dead_fraction = self.comm.allreduce(float(w @ dead), op=MPI.SUM) / total
        qv = self.volume_rate()
        y, speed = wall_speed["hopper"]
        inside = np.isfinite(speed)
        local_mean = qv / self.cross_section_area(np.asarray(y, dtype=float))
        bin_area = float(self.cross_section_area(np.array([np.inf]))[0])
        stagnant_wall = inside & (np.nan_to_num(speed) < ld.stagnant_fraction * local_mean)
        wall_dead = float(stagnant_wall.sum() / max(int(inside.sum()), 1))
        return {
            "dead_zone_fraction": dead_fraction,
            "moving_fraction": 1.0 - dead_fraction,
            "hopper_wall_dead_fraction": wall_dead,
            "hopper_wall_dead_heights": (
                [float(y[stagnant_wall].min()), float(y[stagnant_wall].max())]
                if stagnant_wall.any()
                else None
            ),
            "flow_pattern": "funnel" if wall_dead >= ld.dead_wall_fraction else "mass",
            "stagnant_rule": (
                f"speed below {ld.stagnant_fraction:g} of the mean speed Q_v/A(y) through the "
                f"point's horizontal cross-section ({qv / self._outlet_area():.4g} m/s at the "
                f"outlet, {qv / bin_area:.4g} m/s in the bin); funnel flow when the converging "
                f"wall is stagnant over at least {ld.dead_wall_fraction:g} of its length"
            ),
        }

    def radial_flow(self, sampled) -> dict:
        """Fit v_r ∝ r^k along the axis and the mid-ray of the converging section, r from the
        virtual apex (Beverloo's radial flow: k = −1 plane, −2 conical).

        On a ray at the angle ψ from the axis the section spans r_o/cos ψ … r_t/cos ψ, with
        r_o = r_outlet cos θ_w and r_t = r_transition cos θ_w the heights of the outlet and the
        transition above the apex: the fit takes 2 r_o/cos ψ … 0.8 r_t/cos ψ, so that no sample
        lies in the bin (at θ_w = 60° the fixed range 2 r_outlet … 0.8 r_transition put 68 % of
        the axis's samples there).  A ray whose range is empty (D/B ≥ 0.4) reports null."""
        _, velocity = sampled
        m = self.cfg.mesh
        th = self.theta_w
        y_apex = -0.5 * m.outlet_width / math.tan(th)
        r_out, r_t = 0.5 * m.outlet_width / math.sin(th), 0.5 * m.bin_width / math.sin(th)
        out = {"expected": -1.0 if self.formulation == "plane_strain" else -2.0, "r_range": {}}
        for name, ang in (("axis", 0.0), ("mid_ray", 0.5 * th)):
            stretch = math.cos(th) / math.cos(ang)
            lo, hi = 2.0 * r_out * stretch, 0.8 * r_t * stretch
            out[name] = None
            out["r_range"][name] = [float(lo), float(hi)]
            if lo >= hi:
                continue
            r = np.geomspace(lo, hi, 40)
            pts = np.stack([r * math.sin(ang), y_apex + r * math.cos(ang)], axis=1)
            vv = compat.point_values(velocity, pts)
            vr = -(vv[:, 0] * math.sin(ang) + vv[:, 1] * math.cos(ang))
            ok = np.isfinite(vr) & (vr > 0)
            if ok.sum() > 3:
                out[name] = float(np.polyfit(np.log(r[ok]), np.log(vr[ok]), 1)[0])
        return out

    def profiles(self, sampled) -> dict:
        """Centre-line v_y(y) and outlet v_y(x), m/s.

        Sampled ``PROFILE_INSET`` × B inside the axis and the outlet (and the top): at 1e-9 B,
        dolfinx 0.5's point-in-cell test missed points that close to a cell's edge, and up to
        40 of the 41 outlet values came back null on a fine outlet mesh."""
        _, velocity = sampled
        m = self.cfg.mesh
        inset = PROFILE_INSET * m.bin_width
        y = np.linspace(0.0, m.height, 101)
        x = np.linspace(0.0, 0.5 * m.outlet_width, 41)
        vc = compat.point_values(
            velocity, np.stack([np.full_like(y, inset), np.clip(y, inset, m.height - inset)],
                               axis=1)
        )
        vo = compat.point_values(
            velocity, np.stack([x, np.full_like(x, inset)], axis=1)
        )
        return {
            "centre_line_velocity": {"y": y.tolist(), "v_y": vc[:, 1].tolist()},
            "outlet_velocity": {"x": x.tolist(), "v_y": vo[:, 1].tolist()},
        }

    def results(self, flow) -> dict:
        """The summary's ``results`` (keys in the module docstring; collective)."""
        m, ld = self.cfg.mesh, self.cfg.loading
        row = flow.continuation[-1] if flow.continuation else {}
        sampled = self._sampled(flow) if flow.continuation else None
        out = {
            "geometry": m.geometry,
            "wall": ld.wall,
            "half_angle_deg": m.half_angle_deg,
            "outlet_width": m.outlet_width,
            "density": self._rho,
            "discharge_rate": row.get("discharge_rate"),
            "discharge_volume_rate": row.get("discharge_volume_rate"),
            "beverloo_coefficient": row.get("beverloo_coefficient"),
            "steady": bool(flow.steady),
            "discharge_arrested": bool(flow.arrested),
            "regularization": dict(
                flow.regularization_report(),
                nonlocal_wall=ld.nonlocal_wall if flow.has_nonlocal_pressure else None,
                wall_slip_m_s=(
                    self.wall_slip_per_regularization() * float(flow.regularization.value)
                    if ld.wall == "frictional" else None
                ),
            ),
            "flowing_law": flow.law_report(),
        }
        if sampled is None:  # no continuation step converged: every field key, empty
            out.update(dict.fromkeys(FIELD_RESULTS))
            return out
        friction = self.effective_friction(flow, sampled)
        out["effective_friction_angle_deg"] = friction.pop("effective_friction_angle_deg")
        out["effective_friction"] = dict(
            friction,
            definition=(
                "sin δ = (σ1 − σ3)/(σ1 + σ3), principal stresses compression positive with the "
                "hoop (conical) or out-of-plane (plane) one, median over the developed flow of "
                "bin and hopper"
            ),
        )
        flowing = flow.qp.owned("strain_rate").ravel() > 10 * flow.regularization.value
        out["ellipticity"] = flow.ellipticity_report(flowing)
        speeds = self.wall_speed(sampled)
        out.update(self.stagnation(flow, speeds))
        out["flow_pattern_note"] = None
        if flow.arrested:   # the stagnant zones of a creeping arch are no flow pattern
            out["flow_pattern"] = None
            out["flow_pattern_note"] = (
                "no discharge: the material arches over the outlet (Q ∝ δ^s, s = "
                f"{flow.monitor_exponent:.2f} over the last "
                "halving of δ); the stagnant fractions are those of the regularization's creep"
            )
        out["wall_stresses"] = self.wall_stresses(flow, sampled)
        delta = out["effective_friction_angle_deg"]
        phi_w = (
            ld.wall_friction_deg
            if ld.wall == "frictional"
            else 0.0
            if ld.wall == "smooth"
            else delta
        )
        out["jenike_half_angle_deg"] = (
            jenike_half_angle(delta, phi_w, m.geometry) if delta else None
        )
        out["jenike_note"] = jenike_note(delta or None, phi_w, m.geometry)
        out["radial_flow"] = self.radial_flow(sampled)
        out.update(self.profiles(sampled))
        return out

    # --- plots ------------------------------------------------------------
    def _cell_means(self, name: str) -> np.ndarray:
        qp = self._flow.qp
        return qp.owned(name).reshape(-1, qp.nqp).mean(axis=1)

    def _filling_wall_pressure(self, y, delta_deg: float) -> np.ndarray | None:
        """Janssen's wall pressure of the filled bin, σ_n = K σ_v(z) with the active ratio
        K = (1 − sin δ)/(1 + sin δ), μ_w = tan φ_w (tan δ for rough walls), Pa; of the material
        at rest, ρ0 (the model's reference density, else ``loading.bulk_density``), as the
        filled bin of the ``hopper`` problem is, not of the flowing ρ*; under the overburden
        ``loading.top_pressure`` of the discharge."""
        m, ld = self.cfg.mesh, self.cfg.loading
        if delta_deg is None or ld.wall == "smooth":
            return None
        sd = math.sin(math.radians(delta_deg))
        K = (1 - sd) / (1 + sd)
        mu_w = math.tan(
            math.radians(ld.wall_friction_deg if ld.wall == "frictional" else delta_deg)
        )
        R_h = 0.5 * m.bin_width if self.formulation == "plane_strain" else 0.25 * m.bin_width
        z = m.height - np.asarray(y)
        rho_fill = self.material.reference_density or self.bulk_density()
        sv = analytic.janssen_vertical_stress(z, rho_fill * ld.gravity, R_h, mu_w, K,
                                              surcharge=ld.top_pressure)
        return K * np.asarray(sv)

    def plots(self, writer, results):
        """velocity.png (speed on the mesh, arrows), stagnant.png, ellipticity.png (where the
        steady equations are ill-posed), wall_stresses.png (discharge
        against Janssen's filling pressure in the bin), outlet_velocity.png (collective)."""
        from fenicsgran import plotting

        flow = self._flow
        if not flow.continuation:
            return
        m = self.cfg.mesh
        speed = plotting.gather_cell_field(self.mesh, self._cell_means("speed"), self.comm)
        stagnant = plotting.gather_cell_field(self.mesh, self._cell_means("stagnant"), self.comm)
        lost = plotting.gather_cell_field(
            self.mesh, (self._cell_means("ellipticity_margin") >= 0.0).astype(float), self.comm)
        gx, gy = np.meshgrid(
            np.linspace(0.02, 0.98, 10) * 0.5 * m.bin_width, np.linspace(0.02, 0.98, 24) * m.height
        )
        arrows = np.stack([gx.ravel(), gy.ravel()], axis=1)
        arrow_v = compat.point_values(flow.nodal_fields()[0], arrows)
        lost_of_flowing = results["ellipticity"]["lost_fraction_of_flowing"]
        state = ("\narrested: no flow, the creep of the regularization"
                 if results["discharge_arrested"] else "" if results["steady"]
                 else "\nnot steady: the continuation stopped short of the target δ")
        rate_unit = "kg/(s·m)" if m.geometry == "plane" else "kg/s"
        ell = self.cfg.loading.nonlocal_length
        law = self.cfg.model + (f", ℓ = {ell * 1e3:g} mm" if ell > 0 else "")
        titles = {
            "velocity.png": f"{m.geometry} hopper, {self.cfg.loading.wall} walls, {law}:\n"
                            f"Q = {results['discharge_rate']:.4g} {rate_unit}, "
                            f"C = {results['beverloo_coefficient']:.3f}{state}",
            "stagnant.png": f"stagnant zones: {results['flow_pattern'] or 'no'} flow "
                            f"(dead {results['dead_zone_fraction']:.1%}){state}",
            "ellipticity.png": "steady equations ill-posed: "
                               + (f"{lost_of_flowing:.0%} of the flowing region"
                                  if lost_of_flowing is not None else "no flowing region"),
        }
        if self.comm.rank == 0:
            plt = plotting.pyplot()
            for name, drawn, label in (
                ("velocity.png", speed, "speed (m/s)"),
                ("stagnant.png", stagnant, "stagnant fraction of the cell"),
                ("ellipticity.png", lost, "ellipticity lost (1: cell-mean margin ≥ 0)"),
            ):
                fig, ax = plt.subplots(figsize=(4.2, 6.5))
                x, y, tri, values = drawn
                plotting.field_axes(
                    ax,
                    fig,
                    x,
                    y,
                    values,
                    label,
                    triangles=tri,
                    cmap="viridis" if name == "velocity.png" else "Greys",
                    limits=None if name == "velocity.png" else (0.0, 1.0),
                )
                ax.set_xlabel("x (m)" if m.geometry == "plane" else "r (m)")
                ax.set_ylabel("height above the outlet (m)")
                if name == "velocity.png":
                    ok = np.isfinite(arrow_v[:, 0])
                    ax.quiver(
                        arrows[ok, 0],
                        arrows[ok, 1],
                        arrow_v[ok, 0],
                        arrow_v[ok, 1],
                        color="w",
                        scale=None,
                        width=0.004,
                    )
                ax.set_title(titles[name], fontsize=8)
                plotting.save(fig, writer, name, dpi=110)
        ws = results["wall_stresses"]
        curves_n = [
            plotting.Curve(
                np.array(ws[w]["normal_stress"]) / 1e3, ws[w]["y"], "-", f"{w} wall, discharge"
            )
            for w in ("hopper", "bin")
        ]
        filling = self._filling_wall_pressure(
            ws["bin"]["y"], results.get("effective_friction_angle_deg")
        )
        if filling is not None:
            curves_n.append(
                plotting.Curve(
                    filling / 1e3, ws["bin"]["y"], "--", "bin, filling (Janssen, active K)"
                )
            )
        curves_t = [
            plotting.Curve(np.array(ws[w]["shear_stress"]) / 1e3, ws[w]["y"], "-", w)
            for w in ("hopper", "bin")
        ]
        yt = m.transition_height
        plotting.panels(
            writer,
            "wall_stresses.png",
            [
                plotting.Panel(
                    curves_n,
                    "wall normal stress (kPa, compression +)",
                    "height above the outlet (m)",
                    hlines=(yt,),
                ),
                plotting.Panel(curves_t, "wall shear stress |τ| (kPa)", hlines=(yt,),
                               legend=False),
            ],
            suptitle=f"walls in discharge ({self.cfg.loading.wall}, θ_w = {m.half_angle_deg:g}°)",
            figsize=(9.0, 4.0),
            sharey=True,
        )
        ov = results["outlet_velocity"]
        plotting.panels(
            writer,
            "outlet_velocity.png",
            [
                plotting.Panel(
                    [plotting.Curve(ov["x"], -np.array(ov["v_y"]), "o-", options={"ms": 3})],
                    "distance from the centre line (m)",
                    "downward velocity at the outlet (m/s)",
                )
            ],
            figsize=(5.0, 3.6),
        )


SPEC = ProblemSpec(
    name="hopper_flow",
    problem=HopperFlow,
    description="hopper in developed flow: steady discharge (Eulerian), Beverloo, mass/funnel "
    "flow, wall loads",
    mesh_config=HopperFlowMesh,
    loading_config=HopperFlowLoading,
    models=("hencky_cone", "nikolaevskii"),
    default_model="hencky_cone",
    # the flowing limits: a critical-state friction for the Hencky-cone model (its (1.8) alone
    # is frictionless at ρ*), and a small Stokes/Perzyna viscosity (the outlet's η γ̇ must stay
    # small beside μ p for the rate to follow Beverloo; docs/hopper_flow.md)
    material_defaults={
        "hencky_cone": {"kappa_star": 0.38, "eta": 0.1},
        "nikolaevskii": {"viscosity": 0.1},
    },
    solver_defaults={
        "linesearch": "bt",
        "linesearch_max_it": 40,
        "snes_max_it": 60,
        "snes_stol": 0.0,
        "easy_iterations": 6,
    },
    driver="flow",
)
