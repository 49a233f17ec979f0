"""Cylinder compression (the triaxial test), axisymmetric, with conical shear bands.

The meridian (r, z) of a cylinder of diameter D and height H (H/D = 2 by
default) — the same gmsh builder as the biaxial specimen, with width D/2 —
starts from the isotropic state σ0 = −R I under the confining pressure R (Pa,
compression positive), applied as the traction −R n on the lateral surface.
The axis has u_r = 0; platens: the bottom u_z = 0, the top u_z = −δ(t) with
δ = ε̇ H t; ``loading.platens = "smooth"`` leaves u_r free on them,
``"rough"`` sets u_r = 0.  An optional weak zone (a small ring section at
the bottom of the axis, strength factor on the cone) seeds the band.

History: ``axial_strain`` δ/H, ``axial_stress`` (Pa, compression positive:
the platen force from the discrete virtual work over πD²/4), ``volume_strain``
(dilation positive), ``lateral_bulging`` (largest u_r on the lateral surface
over D/2), ``localization_index``.

``results`` add to those of the biaxial problem (``peak_axial_stress``,
``onset`` with μ, β, N, ν in the band):

* ``cone_semi_angle_deg``: semi-angle of the conical band about the axis,
  90° − the measured inclination of its meridian trace to the radial (least
  compressive) direction;
* ``predicted_cone_semi_angle_deg``: ``double_shearing`` 45° − φ/2 (seed
  double-shearing §6.3) with φ the Mohr–Coulomb angle of the cone on the
  compression meridian, sin φ = 3α/(2√3 + α); ``rudnicki_rice`` 90° − the
  Rudnicki–Rice inclination with μ, β and the N measured in the band at onset
  (N = 1/√3 in axisymmetric compression);
* ``coulomb_peak_axial_stress``: Z of the seed's (6.5) for φ and the cohesion
  c = H tan φ of the cone (Pa), beside the computed peak.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import ufl
from dolfinx import fem
from mpi4py import MPI

from fenicsgran import analytic
from fenicsgran.config import bounds, require
from fenicsgran.problems import ProblemSpec
from fenicsgran.problems.biaxial import Biaxial, BiaxialLoading


@dataclass
class CylinderMesh:
    """``[mesh]``: cylinder geometry (m) and discretization of its meridian."""

    diameter: float = bounds(0.0, lo_open=True, default=1.0)
    height: float = bounds(0.0, lo_open=True, default=2.0)
    size: float = bounds(0.0, lo_open=True, default=0.03, doc="target element size, m")
    weak_zone_size: float = bounds(0.0, default=0.08, doc="side of the weak square at the bottom of the axis, m")
    weak_zone_strength: float = bounds(0.0, 1.0, lo_open=True, default=0.9)
    degree: int = bounds(1, 3, default=2)
    quadrature_degree: int = bounds(1, 6, default=2)
    file: str = bounds(default="", doc="optional .msh file of the meridian with the biaxial groups")

    @property
    def width(self):
        """Meridian width D/2 (the radius), m."""
        return self.diameter / 2

    def validate(self):
        require(self.size <= 0.25 * self.diameter,
                f"mesh.size = {self.size!r} is outside the allowed range (0, {0.25 * self.diameter:g}]")
        require(self.weak_zone_size < 0.25 * self.diameter,
                f"mesh.weak_zone_size = {self.weak_zone_size!r} is outside the allowed range [0, {0.25 * self.diameter:g})")


@dataclass
class CylinderLoading(BiaxialLoading):
    """``[loading]``: as the biaxial test, plus the platen condition."""

    platens: str = bounds(choices=("smooth", "rough"), default="smooth")


class Cylinder(Biaxial):
    formulation = "axisymmetric"

    # --- physics ----------------------------------------------------------
    def dirichlet(self, V):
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
        if self.cfg.loading.platens == "rough":
            bcs += [fem.dirichletbc(zero, fixed(0, g.BOTTOM), V.sub(0)),
                    fem.dirichletbc(zero, fixed(0, g.TOP), V.sub(0))]
        return bcs

    def external_work(self, v):
        n = ufl.FacetNormal(self.mesh)
        r = ufl.SpatialCoordinate(self.mesh)[0]
        return -self.p0 * ufl.dot(n, v) * 2 * math.pi * r * self.ds(self.geo.RIGHT)

    def cross_section(self):
        return math.pi * self.cfg.mesh.width**2

    def specimen_volume(self):
        return math.pi * self.cfg.mesh.width**2 * self.cfg.mesh.height

    def cone_angles(self, mu, beta):
        """Mohr–Coulomb angles of the cone on the compression meridian."""
        return (float(analytic.triaxial_compression_angle(mu)), float(analytic.triaxial_compression_angle(beta)))

    # --- observables ------------------------------------------------------
    def start(self, sim):
        super().start(sim)
        Vr, self._map_r = sim.V.sub(0).collapse()
        xr = Vr.tabulate_dof_coordinates()[: Vr.dofmap.index_map.size_local, 0]
        self._lateral = np.isclose(xr, self.cfg.mesh.width)
        self._n_owned_r = Vr.dofmap.index_map.size_local

    def observe(self, sim):
        row = super().observe(sim)
        ur = sim.u.x.array[self._map_r][: self._n_owned_r][self._lateral]
        bulge = self.comm.allreduce(float(ur.max()) if ur.size else -np.inf, op=MPI.MAX)
        row["lateral_bulging"] = bulge / self.cfg.mesh.width
        return row

    # --- results ----------------------------------------------------------
    def results(self, sim) -> dict:
        out = super().results(sim)
        on = out.get("onset")
        if on:
            pred = out.pop("predicted_inclination_deg")
            out["cone_semi_angle_deg"] = 90.0 - out.pop("band_inclination_deg")
            out["predicted_cone_semi_angle_deg"] = {
                "double_shearing": float(analytic.conical_band_semi_angle_double_shearing(on["phi_deg"])),
                "rudnicki_rice": 90.0 - pred["rudnicki_rice"]}
        mat = sim.material
        alpha = getattr(mat, "alpha_const", None) or getattr(mat.cfg, "alpha0", None)
        if alpha is not None:
            phi = float(analytic.triaxial_compression_angle(alpha))
            H = getattr(mat.cfg, "H", 0.0)
            c = H * math.tan(math.radians(phi))
            out["coulomb_peak_axial_stress"] = float(analytic.triaxial_peak_axial_stress(self.p0, phi, c))
            out["friction_angle_deg"] = phi
        return out

    def plots(self, writer, results):
        super().plots(writer, {**results, "band_inclination_deg": 90.0 - results["cone_semi_angle_deg"],
                               "predicted_inclination_deg": None} if results.get("cone_semi_angle_deg") is not None
                      else results)
        writer.plot("axial_strain", "lateral_bulging", "lateral_bulging.png", "axial strain δ/H",
                    "lateral bulging u_r/(D/2)", "triaxial test: bulging")


PROBLEM = Cylinder
SPEC = ProblemSpec(
    name="cylinder", module=__name__,
    description="triaxial compression of a sand cylinder (axisymmetric); conical band vs theory",
    mesh_config=CylinderMesh, loading_config=CylinderLoading,
    models=("nikolaevskii",), default_model="nikolaevskii")
