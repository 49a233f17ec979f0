"""Cylinder compression (the triaxial test), axisymmetric, with conical shear bands.

Setting: the meridian (r, z) of a cylinder of diameter D and height H (H/D = 2 by default; the
biaxial gmsh builder with width D/2), or the solid cylinder (``mesh.formulation = "3d"``),
starts from σ0 = −R I under the confining pressure R (Pa, compression positive), applied as the
traction −R n on the lateral surface (the current one, J F⁻ᵀN dA0, for the finite-strain
Hencky-cone model: a membrane's pressure follows the specimen).  In 3D,
``mesh.cross_section = "square"`` makes the specimen a square prism of side D (a cuboid
specimen), whose faces y = ±D/2 are confined too or,
with ``loading.lateral_y = "fixed"``, held at u_y = 0: plane strain in the x–z plane, the 3D
counterpart of the biaxial test.  The axis has u_r = 0; platens: the bottom u_z = 0, the
top u_z = −δ(t) with δ = ε̇ H t; ``loading.platens = "smooth"`` leaves u_r free on them,
``"rough"`` sets u_r = 0, ``"rough_bottom"`` only on the bottom (a fixed base under a top cap
that slides freely, which breaks the up–down symmetry).  A weak zone (``mesh.weak_zone_at``:
a ring on the lateral surface, in 3D a cube, with its lower face at
``mesh.weak_zone_elevation`` × H, 0.7 by default; or a small section at the bottom of the
axis; strength factor on the cone) seeds the band;
``mesh.strength_noise`` multiplies it by a random field of the position (in the meridian a field
of (r, z), i.e. of rings; :mod:`fenicsgran.imperfection`).

History: ``axial_strain`` δ/H, ``axial_stress`` (Pa, compression positive: the platen force
from the discrete virtual work over the mesh's platen area: πD²/4 of the meridian, the faceted
circle's of the solid, D² for the prism; for the finite-strain Hencky-cone model the platen's
current area, so that it is the Cauchy stress), ``volume_strain`` (dilation positive, over the
mesh's volume; J − 1 at finite strain),
``lateral_bulging`` (largest u_r on the lateral surface over D/2; of the prism, u·n on its
faces), ``localization_index``.

``results`` add to those of the biaxial problem (``peak_axial_stress``, ``onset`` with μ, β, N,
ν in the band): ``cone_semi_angle_deg`` (deg, about the axis: 90° − the inclination of the
meridian trace to the radial direction); ``predicted_cone_semi_angle_deg`` (``double_shearing``
45° − φ/2, seed double-shearing §6.3, sin φ = 3α/(2√3 + α); ``rudnicki_rice``);
``coulomb_peak_axial_stress`` (Pa, Z of the seed's (6.5) with c = H tan φ) and
``friction_angle_deg`` φ; in 3D ``band_shape`` (conical | planar | diffuse),
``conical_sharpness``, ``conical_bounded`` and ``planar_band`` (azimuth, inclination,
sharpness, ``bounded``, unit normal, and ``across_strike``, the inclination in five strips
along the strike, which tells a plane from a band that is steeper in the middle than at the
lateral surface) from :func:`classify_band_3d`.
When the band is planar, the plane keys of the biaxial test replace the cone's:
``band_inclination_deg`` (the plane's inclination to the horizontal, the least compressive
direction), ``band_normal``, and ``predicted_inclination_deg`` with Rudnicki–Rice for the onset
state measured in the plane band (μ, β, N ≈ 1/√3 in axisymmetric compression) and
``double_shearing`` 45° + φ/2.  Without an onset the cone's keys are there, null.
``band_at_formation`` (inherited) keeps the biaxial convention in every case: its
``inclination_deg`` is the trace's inclination to the least compressive (radial or horizontal)
direction, so a cone's semi-angle is 90° − that value.

Derivation and design notes: docs/cylinder_localization.md ("Formulation notes").
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import ufl
from dolfinx import fem
from mpi4py import MPI

from fenicsgran import analytic, double_shearing, localization, plotting
from fenicsgran.kinematics import VOLUME_WEIGHTS
from fenicsgran.materials.base import FiniteStrainMaterial
from fenicsgran.schema import bounds, require, require_file
from fenicsgran.problems.spec import ProblemSpec
from fenicsgran.problems.biaxial import Biaxial, BiaxialLoading, StrengthNoise


@dataclass
class CylinderMesh(StrengthNoise):
    """``[mesh]``: cylinder geometry (m) and discretization of its meridian."""

    diameter: float = bounds(0.0, lo_open=True, default=1.0)
    height: float = bounds(0.0, lo_open=True, default=2.0)
    size: float = bounds(0.0, lo_open=True, default=0.03, doc="target element size, m")
    weak_zone_size: float = bounds(0.0, default=0.08,
                                   doc="side of the weak zone (mesh.weak_zone_at), m")
    weak_zone_strength: float = bounds(0.0, 1.0, lo_open=True, default=0.9)
    degree: int = bounds(1, 3, default=2)
    quadrature_degree: int = bounds(1, 6, default=2)
    file: str = bounds(default="", doc="optional .msh file: of the meridian with the biaxial "
                                       "groups, or in 3D of the solid with the groups bottom, top, "
                                       "lateral (and lateral_y of the prism)")
    weak_zone_at: str = bounds(choices=("axis_bottom", "lateral", "lateral_segment"),
                               default="lateral",
                               doc="weak square at the bottom of the axis, or a ring on the "
                                   "lateral surface above mid-height (seeds a cone from the "
                                   "surface to the axis); in 3D the lateral zone is a cube on "
                                   "the x axis, and lateral_segment (3D only) the cylinder's "
                                   "part x > R − side in a layer of that thickness, a seed along "
                                   "a chord (strike along y)")
    weak_zone_elevation: float = bounds(0.0, 1.0, default=0.7,
                                        doc="height of the lateral zone's lower face, a fraction "
                                            "of H (a band from the zone needs room to cross the "
                                            "axis before it meets a platen)",
                                        only_for={"weak_zone_at": ("lateral", "lateral_segment")})
    formulation: str = bounds(choices=("axisymmetric", "3d"), default="axisymmetric",
                              doc="meridian with 2πr weights, or the solid cylinder (tetrahedra)")
    cross_section: str = bounds(choices=("circle", "square"), default="circle",
                                doc="3D only: the cylinder, or a square prism of side "
                                    "mesh.diameter (faces normal to x and y; a cuboid specimen)")

    @property
    def width(self):
        """Meridian width D/2 (the radius), m."""
        return self.diameter / 2

    def validate(self):
        """Require an element size and a weak zone that fit the cylinder, and an existing file."""
        require_file("mesh.file", self.file)
        require(self.size <= 0.25 * self.diameter,
                f"mesh.size = {self.size!r} is outside the allowed range (0, "
                f"{0.25 * self.diameter:g}]")
        require(self.weak_zone_size < 0.25 * self.diameter,
                f"mesh.weak_zone_size = {self.weak_zone_size!r} is outside the allowed range [0, "
                f"{0.25 * self.diameter:g})")
        require(self.cross_section == "circle" or self.formulation == "3d",
                f"mesh.cross_section = {self.cross_section!r} needs mesh.formulation = '3d' (the "
                f"meridian is a cylinder's)")
        require(self.weak_zone_at != "lateral_segment" or self.formulation == "3d",
                "mesh.weak_zone_at = 'lateral_segment' needs mesh.formulation = '3d' (in the "
                "meridian a lateral zone is already a ring)")
        if self.weak_zone_at != "axis_bottom":
            top = self.weak_zone_elevation * self.height + self.weak_zone_size
            require(top <= self.height,
                    f"mesh.weak_zone_elevation = {self.weak_zone_elevation!r}: the lateral weak "
                    f"zone (side {self.weak_zone_size:g} m) ends {top:g} m above the bottom, above "
                    f"the top of the specimen ({self.height:g} m)")


@dataclass
class CylinderLoading(BiaxialLoading):
    """``[loading]``: as the biaxial test, plus the platen condition."""

    platens: str = bounds(choices=("smooth", "rough", "rough_bottom"), default="smooth",
                          doc="u_r free on both platens, u_r = 0 on both, or u_r = 0 on the "
                              "bottom only (fixed base, sliding top cap)")
    lateral_y: str = bounds(choices=("confined", "fixed"), default="confined",
                            doc="the square prism's faces y = ±D/2: under the confining pressure "
                                "(triaxial), or u_y = 0 (plane strain in the x–z plane)")


class Cylinder(Biaxial):
    """Triaxial compression, axisymmetric (meridian r ≥ 0, z) or 3D (solid, axis z)."""

    def __init__(self, cfg, comm, material):
        self.formulation = cfg.mesh.formulation
        self.square = cfg.mesh.cross_section == "square"
        self.plane_strain = self.square and cfg.loading.lateral_y == "fixed"   # (check_sections)
        self.shape_3d = None   # classify_band_3d's result (3D, once the band is measured)
        self._platen_area = self._specimen_volume = None   # the mesh's own, when first asked
        # a finite-strain model (total Lagrangian): the confining pressure follows the surface
        self.follower_pressure = isinstance(material, FiniteStrainMaterial)
        self._current_platen_area = None   # the form of the platen's current area (finite strain)
        super().__init__(cfg, comm, material)

    def weak_zone_origin(self):
        """(r, z) of the weak zone's corner: the axis bottom, or the lateral ring (cube) at
        ``weak_zone_elevation`` × H (m)."""
        m = self.cfg.mesh
        if m.weak_zone_at == "axis_bottom":
            return (0.0, 0.0)
        return (m.width - m.weak_zone_size, m.weak_zone_elevation * m.height)   # ring / cube

    def build_mesh(self, create_mesh):
        """The biaxial meridian (axisymmetric) or the gmsh solid cylinder (``3d``)."""
        m = self.cfg.mesh
        if self.formulation == "axisymmetric":
            return super().build_mesh(create_mesh)
        from geometries import cylinder as geo3
        self.geo = geo3
        facets = {geo3.BOTTOM: "bottom", geo3.TOP: "top", geo3.LATERAL: "lateral"}
        if self.square:
            facets[geo3.LATERAL_Y] = "lateral_y"
        return create_mesh(geo3.triaxial_cylinder, comm=self.comm, gdim=3, msh_file=m.file or None,
                           required_facets=facets,
                           diameter=m.diameter, height=m.height, mesh_size=m.size,
                           weak_zone_size=m.weak_zone_size, weak_zone_at=m.weak_zone_at,
                           weak_zone_elevation=m.weak_zone_elevation,
                           cross_section=m.cross_section)

    # --- physics ----------------------------------------------------------
    def dirichlet(self, V):
        """Axis u_r = 0; bottom u_z = 0, top u_z = −δ(t); rough platens also u_r = 0 (both, or
        only the bottom with ``rough_bottom``)."""
        if self.formulation == "3d":
            return self._dirichlet_3d(V)
        g = self.geo
        fdim = self.mesh.topology.dim - 1
        fixed = lambda sub, marker: fem.locate_dofs_topological(  # noqa: E731
            V.sub(sub), fdim, self.facet_tags.find(marker))
        zero = fem.Constant(self.mesh, 0.0)
        self._top_dofs = fixed(1, g.TOP)
        self._minus_delta = fem.Constant(self.mesh, 0.0)
        bcs = [fem.dirichletbc(zero, fixed(0, g.LEFT), V.sub(0)),          # axis: u_r = 0
               fem.dirichletbc(zero, fixed(1, g.BOTTOM), V.sub(1)),
               fem.dirichletbc(self._minus_delta, self._top_dofs, V.sub(1))]
        bcs += [fem.dirichletbc(zero, fixed(0, marker), V.sub(0))
                for marker in self._rough_platens()]
        return bcs

    def _rough_platens(self):
        """The facet markers of the platens with u_r = 0 (rough): none, both, or the bottom."""
        g = self.geo
        return {"smooth": (), "rough": (g.BOTTOM, g.TOP),
                "rough_bottom": (g.BOTTOM,)}[self.cfg.loading.platens]

    def _dirichlet_3d(self, V):
        """Platens u_z; smooth: u_x = u_y = 0 at the bottom centre and u_y = 0 at (R, 0, 0)
        remove the rigid motions; rough: u = 0 (bottom), u_x = u_y = 0 (top); rough_bottom:
        u = 0 on the bottom only (it removes the rigid motions), the top cap slides.  The
        square prism with ``loading.lateral_y = "fixed"``: u_y = 0 on its faces y = ±D/2."""
        g, R = self.geo, self.cfg.mesh.width
        fdim = self.mesh.topology.dim - 1
        zero = fem.Constant(self.mesh, 0.0)
        facets = lambda marker: self.facet_tags.find(marker)  # noqa: E731
        self._top_dofs = fem.locate_dofs_topological(V.sub(2), fdim, facets(g.TOP))
        self._minus_delta = fem.Constant(self.mesh, 0.0)
        bcs = [fem.dirichletbc(zero, fem.locate_dofs_topological(V.sub(2), fdim, facets(g.BOTTOM)),
                               V.sub(2)),
               fem.dirichletbc(self._minus_delta, self._top_dofs, V.sub(2))]
        if self.plane_strain:
            bcs.append(fem.dirichletbc(
                zero, fem.locate_dofs_topological(V.sub(1), fdim, facets(g.LATERAL_Y)), V.sub(1)))
        rough = self._rough_platens()
        for i in (0, 1):
            for marker in rough:
                bcs.append(fem.dirichletbc(
                    zero, fem.locate_dofs_topological(V.sub(i), fdim, facets(marker)), V.sub(i)))
        if rough:
            return bcs
        points = {0: lambda x: np.isclose(x[0], 0) & np.isclose(x[1], 0) & np.isclose(x[2], 0),
                  1: lambda x: (np.isclose(x[0], 0) & np.isclose(x[1], 0) & np.isclose(x[2], 0))
                  | (np.isclose(x[0], R) & np.isclose(x[1], 0) & np.isclose(x[2], 0))}
        for i, where in points.items():
            Vi = V.sub(i).collapse()[0]
            dofs = fem.locate_dofs_geometrical((V.sub(i), Vi), where)
            found = self.comm.allreduce(len(dofs[1]), op=MPI.SUM)
            if found < (1 if i == 0 else 2):
                raise ValueError(
                    "the 3D smooth-platen conditions need mesh vertices at the bottom centre "
                    f"(0, 0, 0) and at (R, 0, 0); the mesh has {found} of them for u_{'xy'[i]} "
                    "(a mesh.file must contain both)")
            bcs.append(fem.dirichletbc(fem.Function(Vi), dofs, V.sub(i)))
        return bcs

    def _lateral_ds(self):
        """The loaded lateral surface with its reference area weight (2πr in the meridian; of
        the square prism, the faces y = ±D/2 too unless they are fixed)."""
        if self.formulation == "3d":
            ds = self.ds(self.geo.LATERAL)
            if self.square and not self.plane_strain:
                ds = ds + self.ds(self.geo.LATERAL_Y)
        else:
            ds = self.ds(self.geo.RIGHT)
        return VOLUME_WEIGHTS[self.formulation](self.mesh), ds

    def external_work(self, v):
        """The confining traction −p0 N on the reference lateral surface (small strain).  For a
        finite-strain model the pressure follows the surface instead (:meth:`extra_residual`)
        and this is 0."""
        if self.follower_pressure:
            return 0
        weight, ds = self._lateral_ds()
        return -self.p0 * ufl.dot(ufl.FacetNormal(self.mesh), v) * weight * ds

    def _nanson_normal(self, sim):
        """J F⁻ᵀ N: the current area vector per reference area of the boundary (3 components;
        in the meridian (r, z, θ), J with the hoop stretch 1 + u_r/R)."""
        N = ufl.FacetNormal(self.mesh)
        if self.formulation != "3d":
            N = ufl.as_vector([N[0], N[1], 0.0])
        F = sim.Fdef
        return ufl.det(F) * ufl.inv(F).T * N

    def extra_residual(self, sim, v):
        """Finite strain: the confining pressure on the current lateral surface,
        ∫ p0 (J F⁻ᵀ N)·v dA0 (Nanson), so that the lateral Cauchy traction stays −p0 n however
        the specimen deforms.  (A dead load on the reference surface raised it as the lateral
        surface grows: by 2 % at 15 % axial strain.)  None for a small-strain model."""
        if not self.follower_pressure:
            return None
        weight, ds = self._lateral_ds()
        v3 = v if self.formulation == "3d" else ufl.as_vector([v[0], v[1], 0.0])
        return self.p0 * ufl.dot(self._nanson_normal(sim), v3) * weight * ds

    def cross_section(self):
        """Platen area (m²), the area the platen force acts on: the mesh's own top face, ∫ds
        over the top platen (2πr-weighted in the meridian), and for a finite-strain model its
        current area ∫ J|F⁻ᵀN| dA0, so that the axial stress is the Cauchy one.  The faceted
        circle of a 3D mesh lies inside πD²/4, by 1.5 % at h = 0.15 m, 0.2 % at 0.05 m; the
        meridian gives πD²/4, the square prism D², exactly."""
        if self._current_platen_area is not None:
            return self.comm.allreduce(fem.assemble_scalar(self._current_platen_area),
                                       op=MPI.SUM)
        if self._platen_area is None:
            form = fem.form(VOLUME_WEIGHTS[self.formulation](self.mesh) * self.ds(self.geo.TOP))
            self._platen_area = self.comm.allreduce(fem.assemble_scalar(form), op=MPI.SUM)
        return self._platen_area

    def specimen_volume(self):
        """Reference volume (m³): the mesh's own, ∫dx (2πr-weighted in the meridian), for the
        same reason as :meth:`cross_section`."""
        if self._specimen_volume is None:
            weight = VOLUME_WEIGHTS[self.formulation](self.mesh)
            form = fem.form(weight * ufl.dx(domain=self.mesh))
            self._specimen_volume = self.comm.allreduce(fem.assemble_scalar(form), op=MPI.SUM)
        return self._specimen_volume

    def cone_angles(self, mu, beta):
        """Mohr–Coulomb angles of the cone on the compression meridian (of the plane-strain
        prism: the plane-strain angles of the biaxial test)."""
        if self.plane_strain:
            return super().cone_angles(mu, beta)
        return (float(analytic.triaxial_compression_angle(mu)),
                float(analytic.triaxial_compression_angle(beta)))

    # --- observables ------------------------------------------------------
    def measurement_points(self, sim):
        """(r, z) of the owned quadrature points and their meridian areas (m²)."""
        if self.formulation == "axisymmetric":
            return super().measurement_points(sim)
        x = sim.qp.evaluate(ufl.SpatialCoordinate(self.mesh))
        vol = sim.qp.point_volumes()
        r = np.hypot(x[:, 0], x[:, 1])
        self.x3q = x
        return np.column_stack([r, x[:, 2]]), vol / (2 * math.pi * np.maximum(r, 1e-12))

    def start(self, sim):
        """The biaxial observables and the lateral-surface nodes of the bulging."""
        super().start(sim)
        if self.follower_pressure:
            nanson = self._nanson_normal(sim)
            weight = VOLUME_WEIGHTS[self.formulation](self.mesh)
            self._current_platen_area = fem.form(ufl.sqrt(ufl.dot(nanson, nanson)) * weight
                                                 * self.ds(self.geo.TOP))
        V0, self._map_x = sim.V.sub(0).collapse()
        n_owned = V0.dofmap.index_map.size_local
        xyz = V0.tabulate_dof_coordinates()[:n_owned]
        R = self.cfg.mesh.width
        r = np.hypot(xyz[:, 0], xyz[:, 1]) if self.formulation == "3d" else xyz[:, 0]
        self._n_owned_r = n_owned
        if self.square:   # the four faces; the outward normal of the x face at the edges
            on_x = np.isclose(np.abs(xyz[:, 0]), R, atol=1e-6 * R)
            on_y = np.isclose(np.abs(xyz[:, 1]), R, atol=1e-6 * R) & ~on_x
            self._lateral = on_x | on_y
            normal = np.column_stack([np.sign(xyz[:, 0]) * on_x, np.sign(xyz[:, 1]) * on_y])
            self._lateral_xy = normal[self._lateral]
        else:
            self._lateral = np.isclose(r, R, atol=1e-6 * R)
            self._lateral_xy = xyz[self._lateral, :2] / np.maximum(r[self._lateral], 1e-12)[:, None]
        if self.formulation == "3d":
            self._map_y = sim.V.sub(1).collapse()[1]

    def measurement_region(self):
        """The meridian region of the biaxial test (axisymmetric); in 3D the solid without the
        platen layers and a ball of 3 weak-zone sides about the weak zone (for a lateral
        segment, the points within 3 sides of its axis, the chord through its centre along y).
        A plane band crosses the axis and ends on the lateral surface, so in 3D neither is
        excluded (the meridian rule would keep only a thin shell between them)."""
        if self.formulation == "axisymmetric":
            return super().measurement_region()
        m, x = self.cfg.mesh, self.x3q
        layer = self.cfg.loading.boundary_layer * m.size
        inside = (x[:, 2] > layer) & (x[:, 2] < m.height - layer)
        half = 0.5 * m.weak_zone_size
        if m.weak_zone_at == "axis_bottom":
            centre = np.array([0.0, 0.0, half])
        else:
            centre = np.array([m.width - half, 0.0, m.weak_zone_elevation * m.height + half])
        offset = x - centre
        if m.weak_zone_at == "lateral_segment":
            offset[:, 1] = 0.0   # the distance to the segment's axis
        return inside & (np.linalg.norm(offset, axis=1) > 3.0 * m.weak_zone_size)

    def observe(self, sim):
        """The biaxial history row and ``lateral_bulging`` (max u_r/(D/2))."""
        row = super().observe(sim)
        arr = sim.u.x.array
        ux = arr[self._map_x][: self._n_owned_r][self._lateral]
        if self.formulation == "3d":   # radial component u·e_r on the lateral surface
            uy = arr[self._map_y][: self._n_owned_r][self._lateral]
            ux = ux * self._lateral_xy[:, 0] + uy * self._lateral_xy[:, 1]
        bulge = self.comm.allreduce(float(ux.max()) if ux.size else -np.inf, op=MPI.MAX)
        row["lateral_bulging"] = bulge / self.cfg.mesh.width
        return row

    # --- results ----------------------------------------------------------
    def measure_band_field(self):
        """The band in the meridian (r, z) (axisymmetric); in 3D in the projection where it is
        sharper, the meridian (a cone) or (x·e_φ, z) for the best azimuth φ (a plane), chosen by
        :func:`classify_band_3d` (collective)."""
        if self.formulation != "3d":
            return super().measure_band_field()
        x3 = self.x3q[self.region]
        self.shape_3d, points, band = classify_band_3d(
            x3, self._band_weight * self.region_volume, bin_width=self.cfg.mesh.size,
            min_sharpness=self.cfg.loading.min_band_sharpness, comm=self.comm,
            radius=lambda azimuth: self.half_width(azimuth + 90.0), volume=self.region_volume)
        return points, band

    def measure_formation(self, weight):
        """As the biaxial test's, in the projection the whole band was measured in: the meridian
        (weights per meridian area) or, for a planar band in 3D, (x·e_φ, z) at its azimuth."""
        if self.formulation != "3d":
            return super().measure_formation(weight)
        # the meridian's weight, volume/(2πr), is the point's own vq
        measure = self.region_volume if self._planar() else self.vq[self.region]
        return localization.measure_band(self.band_xy, weight * measure,
                                         bin_width=self.cfg.mesh.size, comm=self.comm,
                                         measure=measure)

    def region_volumes(self):
        """Volumes (m³) of the measurement region's points: 2π r times their meridian area
        ``vq``, in 3D (where ``vq`` is the volume over 2π r, the meridian's weight) and in the
        axisymmetric meridian alike."""
        r = (np.hypot(self.x3q[self.region][:, 0], self.x3q[self.region][:, 1])
             if self.formulation == "3d" else self.xq[self.region][:, 0])
        return 2 * math.pi * self.vq[self.region] * r

    def half_width(self, azimuth_deg: float) -> float:
        """The specimen's largest |x·e_φ| (m) along e_φ = (cos φ, sin φ): D/2 for the cylinder,
        D/2 (|cos φ| + |sin φ|) for the square prism."""
        R, a = self.cfg.mesh.width, math.radians(azimuth_deg)
        return R * (abs(math.cos(a)) + abs(math.sin(a))) if self.square else R

    def _planar(self):
        """True when the 3D band was classified planar (measured in the plane projection)."""
        return self.shape_3d is not None and self.shape_3d["band_shape"] == "planar"

    def results(self, sim) -> dict:
        """The biaxial ``results``; for a cone (and a diffuse zone) with the cone semi-angles
        instead of the plane inclinations; for a planar band in 3D with the plane's inclination
        to the horizontal, its normal and the double-shearing plane inclination beside the
        Rudnicki–Rice one."""
        self.shape_3d = None
        out = super().results(sim)
        on = out.get("onset")
        if on and not self._planar():
            pred = out.pop("predicted_inclination_deg")
            incl = out.pop("band_inclination_deg")
            out["cone_semi_angle_deg"] = None if incl is None else 90.0 - incl
            out["predicted_cone_semi_angle_deg"] = {
                "double_shearing": float(double_shearing.conical_band_semi_angle(on["phi_deg"])),
                "rudnicki_rice": 90.0 - pred["rudnicki_rice"]}
        elif not on:  # no onset: the cone's keys, empty, in place of the plane's
            out.pop("predicted_inclination_deg", None)
            out.pop("band_inclination_deg", None)
            out["cone_semi_angle_deg"] = None
            out["predicted_cone_semi_angle_deg"] = None
        if on and self._planar():
            out["predicted_inclination_deg"]["double_shearing"] = float(
                double_shearing.plane_band_inclination(on["phi_deg"]))
            out["band_normal"] = self.shape_3d["planar_band"]["normal"]
        if self.shape_3d is not None:
            out.update(self.shape_3d)
        elif self.formulation == "3d":   # no band measured: the 3D keys, null
            out.update(band_shape=None, conical_sharpness=None, conical_bounded=None,
                       planar_band=None)
        mat = sim.material
        alpha, H = mat.cone_at_rest()
        if alpha is not None and not self.plane_strain:   # the triaxial (σ2 = σ3) closed form
            phi = float(analytic.triaxial_compression_angle(alpha))
            c = H * math.tan(math.radians(phi))
            out["coulomb_peak_axial_stress"] = float(
                analytic.triaxial_peak_axial_stress(self.p0, phi, c))
            out["friction_angle_deg"] = phi
        return out

    @property
    def test_name(self) -> str:
        """The test's name in the plot titles."""
        return ("triaxial test (axisymmetric)" if self.formulation == "axisymmetric"
                else "triaxial test (3D)")

    @property
    def band_plot_axes(self):
        """Axis labels of ``band_field.png``: the meridian (r, z) or a planar band's vertical
        section (x·e_φ, z)."""
        if self._planar():
            return ("x·e_φ across the section (m)", "z (m)")
        return ("r (m)", "z (m)")

    def band_plot_extent(self):
        """The meridian r ∈ [0, D/2]; a planar band's vertical section x·e_φ ∈ [−w, w], w the
        specimen's half-width along e_φ (:meth:`half_width`)."""
        (x0, x1), ylim = super().band_plot_extent()
        if not self._planar():
            return (x0, x1), ylim
        w = self.half_width(self.shape_3d["planar_band"]["azimuth_deg"])
        return (-w, w), ylim

    def band_plot_points(self):
        """A planar band: the points of a vertical slab through the axis, normal to the section
        (x·e_φ, z) that contains the band normal (half thickness max(2 h, D/10))."""
        if not self._planar():
            return super().band_plot_points()
        az = self.shape_3d["planar_band"]["azimuth_deg"]
        across = plane_projection(self.x3q[self.region], az + 90.0)[:, 0]   # x·e_⊥
        slab = np.abs(across) < max(2 * self.cfg.mesh.size, 0.1 * self.cfg.mesh.diameter)
        return self.band_xy[slab], self._band_weight[slab]

    def band_label(self, results):
        """Title of the band plots: measured and predicted cone semi-angles (or the plane's
        inclination)."""
        if self._planar():
            azimuth = self.shape_3d["planar_band"]["azimuth_deg"]
            return super().band_label(results) + f", plane at azimuth {azimuth:.0f}°"
        if not results.get("localized"):
            return super().band_label(results)
        pred = results.get("predicted_cone_semi_angle_deg") or {}
        return (f"cone semi-angle {90 - self.band.inclination_deg:.1f}° "
                f"(RR {pred.get('rudnicki_rice', float('nan')):.1f}°, DS "
                f"{pred.get('double_shearing', float('nan')):.1f}°)")

    def plots(self, writer, results):
        """The biaxial figures, ``lateral_bulging.png`` and, for a planar band in 3D,
        ``band_strips.png`` (its inclination in the strips along the strike)."""
        super().plots(writer, results)
        writer.plot("axial_strain", "lateral_bulging", "lateral_bulging.png", "axial strain δ/H",
                    "lateral bulging u_r/(D/2)", "triaxial test: bulging")
        if self._planar() and self.comm.rank == 0:
            self._plot_band_strips(writer, results)

    def _plot_band_strips(self, writer, results):
        """``band_strips.png``: the band's inclination in each strip along its strike against
        the strip's position, beside the whole band's and the predictions (rank 0)."""
        strips = [s for s in self.shape_3d["planar_band"]["across_strike"]
                  if s["inclination_deg"] is not None]
        plt = plotting.pyplot()
        fig, ax = plt.subplots(figsize=(5.5, 4.0))
        ax.plot([0.5 * sum(s["across_m"]) for s in strips],
                [s["inclination_deg"] for s in strips], "o-", label="strip")
        ax.axhline(results["band_inclination_deg"], color="k", lw=0.8,
                   label=f"whole band {results['band_inclination_deg']:.1f}°")
        pred = results.get("predicted_inclination_deg") or {}
        for key, style in (("rudnicki_rice", "--"), ("roscoe", ":"), ("coulomb", "-.")):
            if pred.get(key) is not None:
                ax.axhline(pred[key], color="C3", ls=style, lw=0.8,
                           label=f"{key.replace('_', '–').title()} {pred[key]:.1f}°")
        ax.set_xlabel("position along the strike x·e_⊥ (m)")
        ax.set_ylabel("band inclination to the horizontal (deg)")
        ax.set_title(f"band dip across the strike (azimuth "
                     f"{self.shape_3d['planar_band']['azimuth_deg']:.0f}°)")
        ax.legend(fontsize=8)
        ax.grid(True, alpha=0.3)
        plotting.save(fig, writer, "band_strips.png", dpi=120)


def check_sections(mesh: CylinderMesh, loading: CylinderLoading) -> None:
    """``loading.lateral_y = "fixed"`` holds the faces y = ±D/2 of the square prism only."""
    require(loading.lateral_y == "confined" or mesh.cross_section == "square",
            f"loading.lateral_y = {loading.lateral_y!r} needs mesh.cross_section = 'square' "
            f"(a cylinder has no faces y = ±D/2)")


SPEC = ProblemSpec(
    name="cylinder", problem=Cylinder,
    description="triaxial compression of a sand cylinder (axisymmetric or 3D); conical or planar "
                "band vs theory",
    mesh_config=CylinderMesh, loading_config=CylinderLoading,
    models=("nikolaevskii", "hencky_cone"), default_model="nikolaevskii",
    check_sections=check_sections)


def classify_band_3d(x3, strain_volume, *, bin_width, min_sharpness, comm,
                     azimuth_step_deg=15.0, refine_step_deg=3.0, radius=None, volume=None):
    """Conical or planar band in a solid cylinder (axis z), from the plastic strain field.

    x3: (n, 3) points (m), owned by this rank; strain_volume: (n,) plastic strain after onset
    times the points' volumes (m³).  A cone about the axis is a line in the meridian (r, z),
    measured with the meridian areas (volume/(2πr)); a plane whose normal lies in the vertical
    plane of azimuth φ is a line in the projection (x·e_φ, z), measured with the volumes, scanned
    every ``azimuth_step_deg`` over [0°, 180°) and refined every ``refine_step_deg`` about the best.
    The sharper of the two decides: ``band_shape`` is ``conical`` or ``planar``, or ``diffuse``
    when both sharpness values stay below ``min_sharpness`` or their plastic strain does not fall
    off on both sides of the line (``BandMeasurement.bounded``: a layer along an edge of the
    region, such as the excluded platen layer, is no band).

    Returns ``(shape, points, band)``: ``shape`` has ``band_shape``, ``conical_sharpness``,
    ``conical_bounded`` and ``planar_band`` (``azimuth_deg``, ``inclination_deg`` to the
    horizontal, ``sharpness``, ``bounded``, ``normal``: the plane's unit normal, n_z ≥ 0;
    ``across_strike``: the inclination in five strips along the strike over the specimen's
    ``radius``, its half-width across the strike (m, or a function of the plane's azimuth in
    degrees), :func:`inclination_across_strike`);
    ``points`` are the sharper projection and ``band`` the
    :class:`~fenicsgran.localization.BandMeasurement` in it (collective).

    ``volume``: the points' volumes (m³), the measure of a uniform field in each projection
    (meridian areas volume/(2πr) in the meridian, whose points a 3D mesh spreads ∝ r; without
    it a uniform field's meridian contrast is 0.77 instead of 1, which lowered the conical
    sharpness by about 9 %).
    """
    from fenicsgran import localization

    r = np.hypot(x3[:, 0], x3[:, 1])
    meridian = np.column_stack([r, x3[:, 2]])
    per_area = 1.0 / (2 * math.pi * np.maximum(r, 1e-12))
    conical = localization.measure_band(
        meridian, strain_volume * per_area, bin_width=bin_width, comm=comm,
        measure=None if volume is None else volume * per_area)

    def plane(az_deg):
        pts = plane_projection(x3, az_deg)
        return pts, localization.measure_band(pts, strain_volume, bin_width=bin_width, comm=comm,
                                              measure=volume)

    coarse = {az: plane(az) for az in np.arange(0.0, 180.0, azimuth_step_deg)}
    az0 = max(coarse, key=lambda a: coarse[a][1].sharpness)
    offsets = np.arange(refine_step_deg, azimuth_step_deg, refine_step_deg)
    fine = {az % 180.0: plane(az % 180.0) for az in np.concatenate([az0 - offsets, az0 + offsets])}
    fine[az0] = coarse[az0]
    az = max(fine, key=lambda a: fine[a][1].sharpness)
    pts, band = fine[az]
    th, a = math.radians(band.direction_deg), math.radians(az)
    normal = np.array([-math.sin(th) * math.cos(a), -math.sin(th) * math.sin(a), math.cos(th)])
    normal = normal if normal[2] >= 0.0 else -normal
    # a projection counts when it is sharp and its plastic strain falls off on both sides (a
    # layer along an edge of the region, e.g. under a platen, is neither cone nor plane)
    cone_ok, plane_ok = conical.is_band(min_sharpness), band.is_band(min_sharpness)
    shape = "diffuse"
    if cone_ok or plane_ok:
        shape = ("conical" if cone_ok and (not plane_ok or conical.sharpness >= band.sharpness)
                 else "planar")
    out = {"band_shape": shape, "conical_sharpness": conical.sharpness,
           "conical_bounded": conical.bounded,
           "planar_band": {"azimuth_deg": float(az), "inclination_deg": band.inclination_deg,
                           "sharpness": band.sharpness, "bounded": band.bounded,
                           "normal": [float(v) for v in normal],
                           "across_strike": inclination_across_strike(
                               x3, strain_volume, az, bin_width=bin_width, comm=comm,
                               radius=radius(az) if callable(radius) else radius,
                               min_sharpness=min_sharpness, volume=volume)}}
    if shape == "planar":
        return out, pts, band
    return out, meridian, conical


def inclination_across_strike(x3, strain_volume, azimuth_deg, *, bin_width, comm, strips=5,
                              radius=None, min_sharpness=None, volume=None):
    """The plane band's inclination strip by strip across its strike (collective).

    A plane band of dip direction ``azimuth_deg`` (its normal in that vertical plane) projects
    onto the same line of (x·e_φ, z) from every part of the specimen, so the strips give the
    same inclination; a band that is steeper in the middle than where it meets the lateral
    surface gives a profile.  The solid (``radius`` R, m; by default the points' largest
    distance from the axis) is cut into ``strips`` equal strips of the coordinate x·e_⊥ along
    the strike (e_⊥ = (−sin φ, cos φ)), from −R to R, and the band is measured in each, in the
    same projection (x·e_φ, z) as the whole band (:func:`fenicsgran.localization.measure_band`).

    Returns one dict per strip: ``across_m`` ([lo, hi] of x·e_⊥, m), ``inclination_deg`` (to
    the horizontal) and ``sharpness``, both None where the strip has no plastic strain; the
    inclination is also None where the strip's sharpness is below ``min_sharpness`` or its
    plastic strain does not fall off on both sides of the line (``bounded``; the rule of the
    whole band: no line is reported for a diffuse zone or a layer).
    """
    from fenicsgran import localization

    pts = plane_projection(x3, azimuth_deg)
    across = plane_projection(x3, azimuth_deg + 90.0)[:, 0]
    if radius is None:
        radius = comm.allreduce(float(np.hypot(x3[:, 0], x3[:, 1]).max()) if len(x3) else 0.0,
                                op=MPI.MAX)
    edges = np.linspace(-radius, radius, strips + 1)
    profile = []
    for i, (lo, hi) in enumerate(zip(edges[:-1], edges[1:])):
        sel = (across >= lo) & ((across < hi) | (i == strips - 1))
        entry = {"across_m": [float(lo), float(hi)], "inclination_deg": None, "sharpness": None}
        try:
            band = localization.measure_band(
                pts[sel], strain_volume[sel], bin_width=bin_width, comm=comm,
                measure=None if volume is None else volume[sel])
            sharp = band.bounded if min_sharpness is None else band.is_band(min_sharpness)
            entry.update(inclination_deg=band.inclination_deg if sharp else None,
                         sharpness=band.sharpness)
        except ValueError:   # no plastic strain in this strip (the same answer on every rank)
            pass
        profile.append(entry)
    return profile


def plane_projection(x3, azimuth_deg):
    """(x·e_φ, z) of the points x3 (m), e_φ = (cos φ, sin φ, 0): the vertical section of
    azimuth φ, in which a plane band whose normal lies in that section is a line."""
    a = math.radians(azimuth_deg)
    return np.column_stack([x3[:, :2] @ np.array([math.cos(a), math.sin(a)]), x3[:, 2]])
