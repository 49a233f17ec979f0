"""Straight walls: a normal penalty and a regularized Coulomb friction, as UFL residual terms.

A wall is a facet group with a fixed unit outward normal n (of the material)
and the tangent t = (−n_y, n_x), in the (x, y) plane of a plane-strain or
axisymmetric mesh.  Signs: the wall pressure p_w > 0 in compression; the
residual terms are the virtual work of the wall tractions on the material,
moved to the left-hand side.

* Normal contact, bilateral penalty: p_w = k_n (u·n) with k_n = c M/h
  (Pa/m; M a P-wave modulus, h the element size, c the dimensionless
  ``penalty``): the penetration is 1/c of the elastic strain scale.
* Friction, a viscoplastic regularization of Coulomb's law (rate-dependent
  like the models): t_t = −tan φ_w ⟨p_w⟩₊ v_t/√(v_t² + v_ε²); |t_t| →
  tan φ_w p_w once the slip speed |v_t| ≫ v_ε (m/s).
"""

from __future__ import annotations

from dataclasses import dataclass

import ufl

FRICTIONAL_WALL = {"wall": ("frictional",)}
"""``bounds(only_for=...)`` of the config keys of a frictional wall (``loading.wall``): the
friction angle and the slip regularization, read only for that wall."""


@dataclass(frozen=True)
class Wall:
    """A straight wall: its facet tag and the material's unit outward normal (n_x, n_y) there."""

    tag: int
    normal: tuple

    @property
    def n(self):
        """The unit outward normal (UFL vector)."""
        return ufl.as_vector(list(self.normal))

    @property
    def t(self):
        """The unit tangent t = (−n_y, n_x) (UFL vector)."""
        nx, ny = self.normal
        return ufl.as_vector([-ny, nx])


def penalty_stiffness(penalty: float, wave_modulus: float, mesh):
    """k_n = penalty × M/h (Pa/m), h the cell diameter (UFL)."""
    return penalty * wave_modulus / ufl.CellDiameter(mesh)


def coulomb_shear_traction(friction: float, wall_pressure, slip_velocity, slip_regularization):
    """t_t = −μ_w ⟨p_w⟩₊ v_t/√(v_t² + v_ε²) (Pa): the wall's shear traction on the material."""
    reg = ufl.sqrt(slip_velocity**2 + slip_regularization**2)
    return -friction * ufl.max_value(wall_pressure, 0.0) * slip_velocity / reg


def penalty_wall_residual(
    wall: Wall,
    u,
    slip_velocity,
    v,
    k_n,
    friction: float,
    slip_regularization,
    weight,
    ds,
    activity=1.0,
):
    """∫ (p_w v·n − t_t v·t) weight ds over the wall (N·m per unit thickness, or per radian ×2π).

    u: the displacement (the normal gap u·n); slip_velocity: v_t (m/s, UFL);
    v: the test function; ``activity`` ∈ [0, 1] fades the contact out where
    the material leaves the wall (e.g. below an outlet).  Without friction
    (``friction = 0``) the wall is smooth.
    """
    p_w = activity * k_n * ufl.dot(u, wall.n)
    form = p_w * ufl.dot(v, wall.n) * weight * ds(wall.tag)
    if friction > 0.0:
        t_t = coulomb_shear_traction(friction, p_w, slip_velocity, slip_regularization)
        form -= t_t * ufl.dot(v, wall.t) * weight * ds(wall.tag)
    return form
