"""Plane-strain biaxial compression with shear-band measurement.

Setting: a rectangle W × H (H = 2W by default, gmsh builder
:func:`geometries.rectangle.biaxial_specimen`) starts from σ0 = −p0 I under the confining
pressure p0 (Pa, compression positive), applied as the traction −p0 n on the lateral sides.
Smooth platens: the bottom has u_y = 0, the top u_y = −δ(t) with δ = ε̇ H t (displacement
control), the corner (0, 0) u_x = 0.  A small weak square (strength factor < 1 on the cone) in
the corner (0, 0) triggers a single band; ``mesh.strength_noise`` multiplies the factor by a
Gaussian random field (:mod:`fenicsgran.imperfection`).

History columns: ``axial_strain`` δ/H (compression positive), ``axial_stress`` −R/W (Pa,
compression positive; R the platen reaction per unit thickness), ``volume_strain`` ∫tr ε/A
(dilation positive), ``localization_index`` of the plastic strain rate in the measurement
region, Newton iterations and residual.

``results`` (summary.json): ``peak_axial_stress`` (Pa, compression positive),
``peak_axial_strain``, ``confining_pressure`` (Pa); ``localized`` and ``band_inclination_deg``
(deg, to the least compressive principal direction, the x axis; None if diffuse) with ``band``
(direction, offset, sharpness, second family) and ``band_at_formation`` (inclination and sharpness
of the band on the plastic strain of the first ``loading.formation_strain`` after the onset only,
and that ``axial_strain`` window; the inclination None below the band rule); every key is there in
every path, false or None without a band; ``onset`` (step, axial strain, index, and μ = α, β = Λ, N
= s_II/√J2, ν averaged in the band, with the plane-strain φ, ψ of the seed's (2.2), (2.4),
``critical_hardening_over_G``, the material's ``hardening_over_G`` h/G in the band (None for a
model without a plastic modulus), ``band_admissible`` h ≤ h_crit, and ``averaged_by``, the
weighting of :func:`onset_state`); ``admissibility_warning`` when h > h_crit (Rudnicki–Rice admit
no band at onset); ``predicted_inclination_deg`` (``coulomb`` 45 + φ/2, ``roscoe`` 45 + ψ/2,
``arthur`` 45 + (φ + ψ)/4, ``rudnicki_rice``); ``note`` if no band; ``collapse`` (None, or the
axial strain, axial stress and volume strain at which the run stopped because the axial stress had
fallen to the confining pressure after the peak: a contracting cone that compacts without bound).

Measurement and onset details: docs/biaxial.md.
"""
from __future__ import annotations

import logging
import math
import textwrap
import typing
from dataclasses import dataclass

import numpy as np
import ufl
from dolfinx import fem
from mpi4py import MPI
from petsc4py import PETSc

from fenicsgran import analytic, compat, forms, imperfection, localization, plotting
from fenicsgran.schema import POSITIVE, ConfigError, bounds, require, require_file
from fenicsgran.kinematics import STRAINS
from fenicsgran.problems.base import SolidProblem
from fenicsgran.problems.spec import ProblemSpec

log = logging.getLogger(__name__)


def check_mesh_extent(mesh, extents: dict, path: str) -> None:
    """Refuse a mesh file whose extent differs from the configured sizes (collective).

    ``extents``: config key -> (coordinate axis, expected length from 0), m.
    """
    x = mesh.geometry.x
    for key, (axis, length) in extents.items():
        lo = mesh.comm.allreduce(float(x[:, axis].min()) if len(x) else math.inf, op=MPI.MIN)
        hi = mesh.comm.allreduce(float(x[:, axis].max()) if len(x) else -math.inf, op=MPI.MAX)
        if abs(lo) > 1e-6 * length or abs(hi - length) > 1e-6 * length:
            raise ConfigError(f"mesh.file = {path!r} spans [{lo:g}, {hi:g}] m along axis {axis}, "
                              f"but {key} = {length:g}: set {key} to the mesh's size")


class OnsetState(typing.NamedTuple):
    """The band's material state at onset (:func:`onset_state`)."""

    friction: float            # μ = α
    dilatancy: float           # β = Λ
    N: float                   # s_II/√J2
    averaged_by: str           # the weighting rule
    hardening_modulus: float | None   # h, Pa (None: the model has none)


def onset_state(snapshot: dict, volume: np.ndarray, in_band: np.ndarray, comm) -> OnsetState:
    """The band's material state at onset, averaged over all ranks (:class:`OnsetState`).

    ``snapshot`` holds the measurement region's quadrature points at onset (``stress`` (…, 3, 3)
    Pa, ``friction`` μ = α, ``dilatancy`` β = Λ, ``rate`` the plastic strain rate, 1/s, and,
    for a model that has one, ``hardening`` Rudnicki–Rice's plastic modulus h, Pa), ``volume``
    their volumes (m³, or areas), ``in_band`` the points of the measured band.  The weights,
    the first that is not empty on every rank together (collective):

    1. ``"plastic rate in the band"``: the band's points weighted by plastic rate × volume;
    2. ``"plastic rate in the region"``: the same over the whole region;
    3. ``"volume in the band"``: the band's points by volume, when nothing in the region
       flowed at onset (an onset taken at a peak that the seed alone set).
    """
    rate_weight = snapshot["rate"] * volume
    flowing = rate_weight > 0
    h = snapshot.get("hardening")
    for rule, weight, sel in (("plastic rate in the band", rate_weight, in_band & flowing),
                              ("plastic rate in the region", rate_weight, flowing),
                              ("volume in the band", volume, in_band)):
        N = analytic.stress_state_parameter(snapshot["stress"][sel]) if sel.any() else np.zeros(0)
        w = weight[sel]
        # N is undefined (NaN) at a point without deviatoric stress: left out of N's average
        w_N = np.where(np.isfinite(N), w, 0.0)
        local = np.array([w.sum(), w @ snapshot["friction"][sel], w @ snapshot["dilatancy"][sel],
                          w @ h[sel] if h is not None else 0.0,
                          w_N.sum(), w_N @ np.nan_to_num(N)])
        total = np.zeros_like(local)
        comm.Allreduce(local, total)
        if total[0] > 0 and total[4] > 0:
            mu, beta, h_mean = total[1:4] / total[0]
            return OnsetState(float(mu), float(beta), float(total[5] / total[4]), rule,
                              float(h_mean) if h is not None else None)
    raise ValueError("the measured band holds no quadrature point of the measurement region")


@dataclass
class StrengthNoise:
    """The random imperfection, in ``[mesh]`` of the biaxial and the cylinder tests
    (:mod:`fenicsgran.imperfection`): a Gaussian random field of the cone's strength factor,
    multiplying the weak zone's."""

    strength_noise: float = bounds(0.0, 0.3, default=0.0,
                                   doc="relative amplitude a of the field (0: none)")
    strength_noise_length: float = bounds(0.0, lo_open=True, default=0.1,
                                          doc="correlation length of the field, m",
                                          only_for={"strength_noise": POSITIVE})
    strength_noise_seed: int = bounds(0, default=0, doc="seed of the field",
                                      only_for={"strength_noise": POSITIVE})


@dataclass
class BiaxialMesh(StrengthNoise):
    """``[mesh]``: specimen geometry (m) and discretization."""

    width: float = bounds(0.0, lo_open=True, default=1.0)
    height: float = bounds(0.0, lo_open=True, default=2.0)
    size: float = bounds(0.0, lo_open=True, default=0.04, doc="target element size, m")
    weak_zone_size: float = bounds(0.0, default=0.1,
                                   doc="side of the weak corner square, m (0: none)")
    weak_zone_strength: float = bounds(0.0, 1.0, lo_open=True, default=0.9,
                                       doc="factor on the cone (friction) in the weak zone")
    degree: int = bounds(1, 3, default=2, doc="displacement polynomial degree")
    quadrature_degree: int = bounds(1, 6, default=2)
    file: str = bounds(default="", doc="optional .msh file with the same physical groups")

    def validate(self):
        """Require an element size and a weak square that fit the specimen, and an existing file."""
        require(self.size <= 0.5 * min(self.width, self.height),
                f"mesh.size = {self.size!r} is outside the allowed range (0, "
                f"{0.5 * min(self.width, self.height):g}]")
        require(self.weak_zone_size < 0.5 * self.width,
                f"mesh.weak_zone_size = {self.weak_zone_size!r} is outside the allowed range [0, "
                f"{0.5 * self.width:g})")
        require_file("mesh.file", self.file)


@dataclass
class BiaxialLoading:
    """``[loading]``: confining pressure and displacement-controlled axial compression."""

    confining_pressure: float = bounds(0.0, lo_open=True, default=100.0e3,
                                       doc="p0, Pa, compression positive")
    axial_strain: float = bounds(0.0, 0.5, lo_open=True, default=0.03, doc="final δ/H")
    axial_strain_rate: float = bounds(0.0, lo_open=True, default=1.0e-3, doc="ε̇, 1/s")
    steps: int = bounds(1, 100000, default=120, doc="nominal number of steps")
    onset_index: float = bounds(1.0, lo_open=True, default=2.0,
                                doc="localization index marking the onset of localization")
    boundary_layer: float = bounds(0.0, default=2.0,
                                   doc="excluded boundary layer, in element sizes")
    min_band_sharpness: float = bounds(1.0, default=3.0,
                                       doc="projection sharpness below which the plastic zone "
                                           "counts as diffuse")
    formation_strain: float = bounds(0.0, 0.5, lo_open=True, default=1.0e-3,
                                     doc="axial strain after the onset over which the band is "
                                         "measured as it forms (results.band_at_formation)")

    def validate(self):
        """Require a finite duration ε/ε̇ whose nominal step is resolvable in floating point."""
        t_end = self.axial_strain / self.axial_strain_rate
        require(math.isfinite(t_end) and t_end + t_end / self.steps != t_end,
                f"loading.axial_strain_rate = {self.axial_strain_rate!r} gives a duration "
                f"axial_strain/axial_strain_rate = {t_end:g} s that cannot be stepped "
                f"(non-finite, or steps below the resolution of the end time)")


class Biaxial(SolidProblem):
    """The biaxial test: a plane-strain rectangle, smooth platens (see the module docstring)."""

    formulation = "plane_strain"

    def __init__(self, cfg, comm, material):
        from geometries import create_mesh

        super().__init__(cfg, comm, material)
        m, ld = cfg.mesh, cfg.loading
        from geometries import rectangle as geo
        self.geo = geo
        self.mesh, self.cell_tags, self.facet_tags = self.build_mesh(create_mesh)
        self.degree, self.quadrature_degree = m.degree, m.quadrature_degree
        self.p0 = ld.confining_pressure
        self.delta = fem.Constant(self.mesh, PETSc.ScalarType(0.0))
        self.ds = ufl.Measure("ds", domain=self.mesh, subdomain_data=self.facet_tags)
        S = compat.scalar_space(self.mesh, "DG", 0)
        self.strength = fem.Function(S, name="strength_factor")
        self.strength.x.array[:] = 1.0
        weak = self.cell_tags.indices[self.cell_tags.values == self.geo.WEAK_ZONE]
        self.strength.x.array[weak] = m.weak_zone_strength
        if m.strength_noise > 0:
            gdim = self.mesh.geometry.dim   # DG0 dof coordinates: the cell midpoints
            self.strength.x.array[:] *= imperfection.strength_noise(
                S.tabulate_dof_coordinates()[:, :gdim], m.strength_noise,
                m.strength_noise_length, m.strength_noise_seed)
        self.rows = []
        self.onset = None
        self.band = None

    def build_mesh(self, create_mesh):
        """(mesh, cell tags, facet tags) of the specimen with its weak zone (or ``mesh.file``)."""
        m = self.cfg.mesh
        g = self.geo
        out = create_mesh(g.biaxial_specimen, comm=self.comm, gdim=2, msh_file=m.file or None,
                          required_facets={g.BOTTOM: "bottom", g.TOP: "top", g.LEFT: "left",
                                           g.RIGHT: "right"},
                          width=m.width, height=m.height, mesh_size=m.size,
                          weak_zone_size=m.weak_zone_size,
                          weak_zone_origin=self.weak_zone_origin())
        if m.file:
            check_mesh_extent(out[0], {"mesh.width": (0, m.width), "mesh.height": (1, m.height)},
                              m.file)
        return out

    def weak_zone_origin(self):
        """Lower-left corner of the weak square: the specimen's corner (0, 0)."""
        return (0.0, 0.0)

    # --- physics ----------------------------------------------------------
    def initial_stress(self):
        """σ0 = −p0 I (tension positive): isotropic confinement, in equilibrium with the load."""
        return -self.p0 * ufl.Identity(3)

    def strength_factor(self):
        """The DG0 factor on the cone: ``mesh.weak_zone_strength`` in the weak zone, 1 elsewhere,
        times the random field of ``mesh.strength_noise`` if any."""
        return self.strength

    def output_fields(self, sim):
        """With ``mesh.strength_noise``, the strength factor (the imperfection) for the XDMF."""
        return {"strength_factor": self.strength} if self.cfg.mesh.strength_noise > 0 else {}

    def dirichlet(self, V):
        """Bottom u_y = 0, top u_y = −δ(t), corner (0, 0) u_x = 0 (smooth platens)."""
        g = self.geo
        fdim = self.mesh.topology.dim - 1
        Vy, _ = V.sub(1).collapse()
        bottom = fem.locate_dofs_topological(V.sub(1), fdim, self.facet_tags.find(g.BOTTOM))
        top = fem.locate_dofs_topological(V.sub(1), fdim, self.facet_tags.find(g.TOP))
        corner = fem.locate_dofs_geometrical(
            (V.sub(0), V.sub(0).collapse()[0]),
            lambda x: np.isclose(x[0], 0.0) & np.isclose(x[1], 0.0))
        zero_y = fem.Constant(self.mesh, PETSc.ScalarType(0.0))
        self._top_dofs = top
        self._minus_delta = fem.Constant(self.mesh, PETSc.ScalarType(0.0))
        return [fem.dirichletbc(zero_y, bottom, V.sub(1)),
                fem.dirichletbc(self._minus_delta, top, V.sub(1)),
                fem.dirichletbc(fem.Function(V.sub(0).collapse()[0]), corner, V.sub(0))]

    def external_work(self, v):
        """The confining traction −p0 n on the lateral sides."""
        n = ufl.FacetNormal(self.mesh)
        g = self.geo
        return -self.p0 * ufl.dot(n, v) * (self.ds(g.LEFT) + self.ds(g.RIGHT))

    def time_span(self):
        """(``axial_strain``/``axial_strain_rate``, that over ``loading.steps``), s."""
        ld = self.cfg.loading
        t_end = ld.axial_strain / ld.axial_strain_rate
        return t_end, t_end / ld.steps

    def set_load(self, t):
        """Top platen displacement −δ(t) = −ε̇ H t (m)."""
        ld, m = self.cfg.loading, self.cfg.mesh
        self._minus_delta.value = -ld.axial_strain_rate * m.height * t

    # --- observables ------------------------------------------------------
    def start(self, sim):
        """Compile the observables' forms and the measurement region (collective)."""
        V, m = sim.V, self.cfg.mesh
        self._w = fem.Function(V)   # virtual displacement: unit u_y on the top platen
        self._w.x.array[self._top_dofs] = 1.0
        strain = STRAINS[self.formulation]
        sig = sim.qp.functions["stress"]
        weight = sim.volume_weight
        # the platen force: the virtual work of the committed stress on the unit platen motion
        # (P = Jσ F⁻ᵀ against ∇w at finite strain, σ : sym ∇w at small strain)
        self._reaction = fem.form(forms.internal_virtual_work(sim, sig, self._w))
        # the volume change: ∫ (J − 1) dV0 at finite strain, ∫ tr ε dV0 at small strain
        dilation = ufl.det(sim.Fdef) - 1 if sim.finite_strain else ufl.tr(strain(sim.u))
        self._volume = fem.form(dilation * weight * sim.dx)
        self._volume0 = self.specimen_volume()
        # quadrature points of owned cells and their areas in the measurement plane
        self.xq, self.vq = self.measurement_points(sim)
        self.n_owned_cells = sim.qp.n_owned
        self.region = self.measurement_region()
        self.region_volume = self.region_volumes()   # fixed: reference points
        if self.comm.allreduce(int(self.region.sum())) == 0 and self.comm.rank == 0:
            log.warning("the band measurement region (away from the weak zone and %.3g m from the "
                        "boundary) is empty: the mesh is too coarse to measure a band",
                        self.cfg.loading.boundary_layer * m.size)
        self.nu = sim.material.poisson_ratio
        self.peak = (0.0, 0.0)
        self._last = (0.0, 0.0, 0.0)   # the last row's (axial strain, axial stress, ε_v)
        self.collapse = None           # the state where the specimen collapsed (finished)
        self._diffuse_seen = False
        self._at_peak = None
        self._since_peak = np.zeros(self.region.sum())
        self._band_weight = np.zeros(self.region.sum())
        self._formation_weight = np.zeros(self.region.sum())
        self._formation_since_peak = np.zeros(self.region.sum())
        self._steps_since_peak = 0

    def measurement_region(self):
        """Mask of the measurement points more than ``loading.boundary_layer`` elements from the
        specimen's sides and 3 weak-zone sides from the weak zone (the band away from its seed
        and the boundaries)."""
        m = self.cfg.mesh
        layer = self.cfg.loading.boundary_layer * m.size
        X, Y = self.xq[:, 0], self.xq[:, 1]
        inside = (X > layer) & (X < m.width - layer) & (Y > layer) & (Y < m.height - layer)
        wx, wy = self.weak_zone_origin()
        half = 0.5 * m.weak_zone_size
        return inside & (np.hypot(X - wx - half, Y - wy - half) > 3.0 * m.weak_zone_size)

    def measurement_points(self, sim):
        """(x, y) of the owned quadrature points and their areas (m²): the band's plane."""
        x = ufl.SpatialCoordinate(self.mesh)
        return sim.qp.evaluate(x)[:, :2], sim.qp.point_volumes()

    def region_volumes(self):
        """Volumes of the measurement region's points: m² per metre of thickness in plane
        strain.  The weights of the localization index and of the onset state (an average over
        the material, not over a projection); computed once, at the start, as
        ``region_volume``."""
        return self.vq[self.region]

    def cross_section(self):
        """Platen area carrying the axial force: W per unit thickness (m)."""
        return self.cfg.mesh.width

    def specimen_volume(self):
        """Reference volume: W·H per unit thickness (m²)."""
        return self.cfg.mesh.width * self.cfg.mesh.height

    def cone_angles(self, mu, beta):
        """(φ, ψ) in degrees that the cone's μ = α, β = Λ stand for: plane strain, (2.2), (2.4)."""
        return (float(analytic.plane_strain_friction_angle(mu, beta)),
                float(analytic.plane_strain_dilatancy_angle(beta)))

    def _sum(self, form):
        return self.comm.allreduce(fem.assemble_scalar(form), op=MPI.SUM)

    def observe(self, sim):
        """History row: axial strain, axial stress (Pa, compression +), volume strain, index."""
        ld = self.cfg.loading
        eps_a = ld.axial_strain_rate * sim.t
        sigma_a = -self._sum(self._reaction) / self.cross_section()
        eps_v = self._sum(self._volume) / self._volume0
        rate = sim.qp.owned("plastic_strain_rate")[self.region]
        index = localization.localization_index(rate * self.region_volume, self.comm)
        if sigma_a > self.peak[1]:
            self.peak = (eps_a, sigma_a)
            self._at_peak = self._snapshot(sim, eps_a, index)
            self._since_peak[:] = 0.0
            self._formation_since_peak[:] = 0.0
            self._steps_since_peak = 0
        else:
            self._since_peak += rate * sim.dt.value
            self._steps_since_peak += 1
            # the first step after the peak is always in the window, even if it is longer
            if (eps_a <= self.peak[0] + ld.formation_strain * (1 + 1e-9)
                    or self._steps_since_peak == 1):
                self._formation_since_peak += rate * sim.dt.value
        # onset: the index exceeds the threshold after plastic flow has once been diffuse
        # (the first plastic points at first yield also give a high index)
        if 0.0 < index <= ld.onset_index:
            self._diffuse_seen = True
        if self.onset is None and self._diffuse_seen and index > ld.onset_index:
            self.onset = self._snapshot(sim, eps_a, index)
        if self.onset is not None:
            self._band_weight += rate * sim.dt.value
            if eps_a <= self.onset["axial_strain"] + ld.formation_strain * (1 + 1e-9):
                self._formation_weight += rate * sim.dt.value
        self._last = (eps_a, sigma_a, eps_v)
        return {"axial_strain": eps_a, "axial_stress": sigma_a, "volume_strain": eps_v,
                "localization_index": index}

    def finished(self, sim):
        """Stop when the specimen has collapsed: after a peak above the confining pressure p0 (by
        more than 1 %) the axial stress has fallen to p0 or below, i.e. the deviatoric strength
        is gone.  A frictional cone keeps σ_axial > p0 on its residual plateau; a contracting
        cone (Λ < 0) can compact without bound and then carries tension, and nothing after that
        is a compression test (a run taken on reached ε_v = −10⁸)."""
        eps_a, sigma_a, eps_v = self._last
        if self.peak[1] > 1.01 * self.p0 and sigma_a <= self.p0:   # a real peak, then none
            self.collapse = {"axial_strain": eps_a, "axial_stress": sigma_a,
                             "volume_strain": eps_v}
            if self.comm.rank == 0:   # the same on every rank: say it once
                log.warning("the specimen has collapsed: axial stress %.4g kPa ≤ the confining "
                            "pressure %.4g kPa at axial strain %.4g %% (volume strain %.3g), after "
                            "the peak of %.4g kPa", sigma_a / 1e3, self.p0 / 1e3, 100 * eps_a,
                            eps_v, self.peak[1] / 1e3)
            return (f"collapse: the axial stress fell to the confining pressure after the peak "
                    f"(at axial strain {eps_a:.6g}, volume strain {eps_v:.4g})")
        return None

    def _snapshot(self, sim, eps_a, index):
        """Material state in the measurement region when localization sets in."""
        sel = self.region
        return {"step": sim.step_count, "axial_strain": eps_a, "localization_index": index,
                "stress": sim.qp.owned("stress")[sel], "friction": sim.qp.owned("friction")[sel],
                "dilatancy": sim.qp.owned("dilatancy")[sel],
                "rate": sim.qp.owned("plastic_strain_rate")[sel],
                "hardening": (sim.qp.owned("hardening_modulus")[sel]
                              if "hardening_modulus" in sim.field_names else None)}

    def progress(self, row):
        """Log text: axial strain, axial stress (kPa), volume strain, localization index."""
        return (f"axial strain {row['axial_strain']:.4%}  axial stress "
                f"{row['axial_stress'] / 1e3:.2f} kPa  eps_v {row['volume_strain']:+.3e}  loc "
                f"{row['localization_index']:.2f}")

    # --- results ----------------------------------------------------------
    def results(self, sim) -> dict:
        """The summary's ``results`` (keys in the module docstring; collective)."""
        out = {"peak_axial_stress": self.peak[1], "peak_axial_strain": self.peak[0],
               "confining_pressure": self.p0, "collapse": self.collapse}
        if (self.onset is None and self._at_peak is not None
                and self.peak[0] < sim.t * self.cfg.loading.axial_strain_rate):
            if self.comm.rank == 0:   # the same on every rank: say it once
                log.warning("localization index never rose after diffuse plastic flow: onset "
                            "taken at the peak")
            self.onset = dict(self._at_peak, criterion="peak")
            self._band_weight = self._since_peak
            self._formation_weight = self._formation_since_peak
        # the keys of every path (those of a band null without one)
        out.update(localized=False, band_inclination_deg=None, band=None, onset=None,
                   predicted_inclination_deg=None, band_at_formation=None)
        if self.onset is None:
            out["note"] = ("no localization detected (localization index stayed below "
                           "loading.onset_index)")
            return out
        try:
            xr, band = self.measure_band_field()
        except ValueError:   # no plastic flow after onset in the measurement region
            out["note"] = "no plastic flow after onset in the measurement region"
            return out
        self.band, self.band_xy = band, xr
        in_band = localization.band_mask(xr, band, half_width=1.5 * self.cfg.mesh.size)
        on = self.onset
        try:
            state = onset_state(on, self.region_volume, in_band, self.comm)
        except ValueError as err:   # an empty band: nothing to take the onset state from
            out["note"] = str(err)
            return out
        mu, beta, N = state.friction, state.dilatancy, state.N
        phi, psi = self.cone_angles(mu, beta)
        pred = analytic.predicted_inclinations(phi, psi, mu=mu, beta=beta, N=N, nu=self.nu)
        h_crit = float(analytic.rudnicki_rice_critical_hardening(
            mu, beta, float(np.clip(N, -1 / np.sqrt(3), 1 / np.sqrt(3))), self.nu))
        G = sim.material.shear_modulus
        h = (state.hardening_modulus / G
             if state.hardening_modulus is not None and G is not None else None)
        localized = band.is_band(self.cfg.loading.min_band_sharpness)
        out.update(
            localized=bool(localized),
            band_inclination_deg=band.inclination_deg if localized else None,
            band={"direction_deg": band.direction_deg, "offset": band.offset,
                  "sharpness": band.sharpness, "bounded": band.bounded,
                  "second_inclination_deg": band.second_inclination_deg,
                  "second_sharpness": band.second_sharpness},
            onset={"step": on["step"], "axial_strain": on["axial_strain"],
                   "localization_index": on["localization_index"],
                   "friction": mu, "dilatancy": beta, "N": N, "poisson_ratio": self.nu,
                   "phi_deg": phi, "psi_deg": psi,
                   "criterion": on.get("criterion", "localization_index"),
                   "averaged_by": state.averaged_by, "critical_hardening_over_G": h_crit,
                   "hardening_over_G": h,
                   "band_admissible": None if h is None else bool(h <= h_crit)},
            predicted_inclination_deg={k: float(v) for k, v in pred.items()},
        )
        if localized:
            out["band_at_formation"] = self.formation_band()
        if h is not None and h > h_crit:
            consequence = ("so the band grew from the imperfection through the viscous "
                           "regularization; compare its angle with theirs with care"
                           if localized else "and none formed")
            out["admissibility_warning"] = (
                f"at onset the hardening modulus h/G = {h:.3g} in the band is above "
                f"Rudnicki–Rice's critical h_crit/G = {h_crit:.3g}: their rate-independent "
                f"analysis admits no band at that state, {consequence} (docs/biaxial.md)")
            if self.comm.rank == 0:   # the same on every rank: say it once
                log.warning("%s", out["admissibility_warning"])
        if not localized:
            zone = (f"diffuse plastic zone (band sharpness {band.sharpness:.2f} < "
                    f"{self.cfg.loading.min_band_sharpness:g})"
                    if band.sharpness < self.cfg.loading.min_band_sharpness else
                    f"a plastic zone along an edge of the measurement region (sharpness "
                    f"{band.sharpness:.2f}, but its plastic strain does not fall off on both "
                    f"sides: a layer, not a band)")
            h_crit_text = f"h_crit/G = {out['onset']['critical_hardening_over_G']:.3f}"
            out["note"] = (f"{zone}: no band angle reported; " + (
                f"the hardening modulus is below Rudnicki–Rice's {h_crit_text}, so a band is "
                f"admissible but has not formed by the end of the run"
                if out["onset"]["band_admissible"] else
                f"Rudnicki–Rice allows a band once the hardening modulus is below "
                f"{h_crit_text}"))
        return out

    def formation_band(self) -> dict:
        """The band as it forms: measured like the whole band, on the plastic strain of the first
        ``loading.formation_strain`` of axial strain after the onset only.  Rudnicki–Rice's angle
        is that of the bifurcation at onset; afterwards the stress in a band that carries the
        deformation rotates (docs/cylinder_localization.md), so the whole band's inclination
        mixes the formation with what follows it.  ``axial_strain`` is the window."""
        eps0 = self.onset["axial_strain"]
        window = [eps0, eps0 + self.cfg.loading.formation_strain]
        try:
            band = self.measure_formation(self._formation_weight)
        except ValueError as err:   # no plastic flow in the window's measurement region
            return {"axial_strain": window, "inclination_deg": None, "sharpness": None,
                    "bounded": None, "note": str(err)}
        out = {"axial_strain": window, "inclination_deg": band.inclination_deg,
               "sharpness": band.sharpness, "bounded": band.bounded}
        min_sharpness = self.cfg.loading.min_band_sharpness
        if not band.is_band(min_sharpness):   # as for the whole band: no angle of a diffuse zone
            out["inclination_deg"] = None
            out["note"] = (f"the plastic strain of the window is no band yet (sharpness "
                           f"{band.sharpness:.2f}, min {min_sharpness:g}, bounded "
                           f"{band.bounded}): lengthen loading.formation_strain")
        return out

    def _measure_in_plane(self, x, weight):
        """The band of ``weight`` (plastic strain per point of the measurement region) at the
        points ``x`` of the specimen plane, each point weighted by its area, which is also the
        measure of a uniform field (collective)."""
        measure = self.vq[self.region]
        return localization.measure_band(x, weight * measure, bin_width=self.cfg.mesh.size,
                                         comm=self.comm, least_compressive=0.0, measure=measure)

    def measure_formation(self, weight):
        """The band measurement on ``weight`` (plastic strain per point), in the projection of the
        whole band (collective)."""
        return self._measure_in_plane(self.band_xy, weight)

    def measure_band_field(self):
        """(points, band): the measurement region's points in the specimen plane (m) and the
        band measured on their plastic strain after onset times their area (collective; raises
        ValueError when there is no plastic flow after onset)."""
        xr = self.xq[self.region]
        return xr, self._measure_in_plane(xr, self._band_weight)

    def band_plot_points(self):
        """(points, plastic strain after onset) drawn in ``band_field.png`` for a 3D specimen."""
        return self.band_xy, self._band_weight

    band_plot_axes = ("x (m)", "y (m)")
    """Axis labels of ``band_field.png``."""

    def band_plot_extent(self):
        """(x range, y range) of ``band_field.png`` in the coordinates of the band projection."""
        m = self.cfg.mesh
        return (0.0, m.width), (0.0, m.height)

    def plots(self, writer, results):
        """``stress_strain.png`` (onset marked), ``volume_strain.png``, ``band_field.png``,
        ``band_scan.png``."""
        marks = {}
        if results.get("onset"):
            on = results["onset"]
            row = next((r for r in writer.rows if r["step"] == on["step"]), None)
            if row:
                name = ("peak (no localization onset detected)" if on.get("criterion") == "peak"
                        else "onset of localization" if results.get("localized")
                        else "localization-index onset (no band formed)")
                marks[name] = (row["axial_strain"], row["axial_stress"] / 1e3)
        for r in writer.rows:
            r["axial_stress_kPa"] = r["axial_stress"] / 1e3
        writer.plot("axial_strain", "axial_stress_kPa", "stress_strain.png", "axial strain δ/H",
                    "axial stress (kPa, compression +)", f"{self.test_name}: stress–strain", marks)
        writer.plot("axial_strain", "volume_strain", "volume_strain.png", "axial strain δ/H",
                    "volume strain (dilation +)", f"{self.test_name}: volume change")
        if self.band is not None:
            self._plot_band_field(writer, results)
        if self.band is not None and self.comm.rank == 0:
            plt = plotting.pyplot()
            fig, ax = plt.subplots(figsize=(5.5, 4.0))
            ang = np.asarray(self.band.angles_deg)
            ax.plot(ang, self.band.scores)
            ax.axvline(self.band.direction_deg, color="k", ls="--", lw=0.8)
            ax.set_xlabel("band direction to the x axis (deg)")
            ax.set_ylabel("projection sharpness")
            ax.set_title(f"band inclination {self.band.inclination_deg:.1f}°"
                         if results.get("localized") else
                         f"sharpest projection {self.band.inclination_deg:.1f}° (diffuse zone, "
                         f"no band)")
            plotting.save(fig, writer, "band_scan.png", dpi=120)


    @property
    def test_name(self) -> str:
        """The test's name in the plot titles."""
        return "biaxial test"

    def band_label(self, results):
        """Title of the band plots: measured and Rudnicki–Rice inclinations (a diffuse zone:
        the direction of its sharpest projection, which is no band)."""
        pred = results.get("predicted_inclination_deg") or {}
        if not results.get("localized"):
            return (f"diffuse plastic zone, no band (sharpest projection at "
                    f"{self.band.inclination_deg:.1f}°)")
        return (f"band {self.band.inclination_deg:.1f}° (RR "
                f"{pred.get('rudnicki_rice', float('nan')):.1f}°)")

    def _plot_band_field(self, writer, results):
        """PNG of the plastic strain accumulated after onset, drawn on the mesh (cell averages of
        the measurement region; a 3D specimen: contours in the meridian projection), with the
        measured band line (collective)."""
        nqp = len(self.vq) // max(self.n_owned_cells, 1) if self.n_owned_cells else 1
        full = np.full(len(self.vq), np.nan)
        full[self.region] = self._band_weight
        if self.mesh.topology.dim == 2:
            # mean over the cell's points in the measurement region (NaN: none, not drawn)
            cells = full.reshape(-1, nqp)
            counted = np.isfinite(cells).sum(axis=1)
            per_cell = np.where(counted > 0, np.nansum(cells, axis=1) / np.maximum(counted, 1),
                                np.nan)
            drawn = plotting.gather_cell_field(self.mesh, per_cell, self.comm)
        else:
            parts = self.comm.gather(self.band_plot_points(), root=0)
            drawn = None
            if self.comm.rank == 0:
                xy = np.concatenate([p[0] for p in parts])
                drawn = (xy[:, 0], xy[:, 1], None, np.concatenate([p[1] for p in parts]))
        if self.comm.rank != 0:
            return
        plt = plotting.pyplot()
        m = self.cfg.mesh
        xlim, ylim = self.band_plot_extent()
        aspect = (xlim[1] - xlim[0]) / (ylim[1] - ylim[0])
        fig, ax = plt.subplots(figsize=(max(3.6, 1.8 + 5.0 * aspect), 6.5)
                               if self.mesh.topology.dim == 3 else (4.2, 6.5))
        x, y, triangles, values = drawn
        plotting.field_axes(ax, fig, x, y, values, "plastic shear strain after onset",
                            triangles=triangles)
        th = np.radians(self.band.direction_deg)
        nrm = np.array([-np.sin(th), np.cos(th)])
        t = np.array([np.cos(th), np.sin(th)])
        p0 = nrm * self.band.offset
        s = np.linspace(-3, 3, 2) * max(m.width, m.height)
        ax.plot(p0[0] + s * t[0], p0[1] + s * t[1], "r--", lw=1,
                label="measured band" if results.get("localized") else "sharpest projection")
        predicted = (results.get("predicted_inclination_deg") or {}).get("rudnicki_rice")
        if predicted is not None and results.get("band_inclination_deg") is not None:
            # the Rudnicki–Rice line with the measured band's sense, through the point of the
            # measured line nearest the centre of the drawn field
            c = np.array([np.mean(x), np.mean(y)])
            c = p0 + ((c - p0) @ t) * t
            thp = np.radians(predicted if self.band.direction_deg < 90.0 else 180.0 - predicted)
            tp = np.array([np.cos(thp), np.sin(thp)])
            ax.plot(c[0] + s * tp[0], c[1] + s * tp[1], ls=":", color="tab:orange", lw=1.5,
                    label="Rudnicki–Rice")
        ax.legend(loc="lower left", fontsize=7)
        ax.set_xlim(*xlim)
        ax.set_ylim(*ylim)
        ax.set_xlabel(self.band_plot_axes[0])
        ax.set_ylabel(self.band_plot_axes[1])
        width = fig.get_size_inches()[0]
        ax.set_title(textwrap.fill(self.band_label(results), width=max(int(width * 9), 30)),
                     fontsize=9)
        plotting.save(fig, writer, "band_field.png", dpi=110)


SPEC = ProblemSpec(
    name="biaxial", problem=Biaxial,
    description="plane-strain biaxial compression of a sand specimen; shear band angle vs theory",
    mesh_config=BiaxialMesh, loading_config=BiaxialLoading,
    models=("nikolaevskii",), default_model="nikolaevskii")
