"""Kinematics: displacement gradients embedded in 3×3 for each formulation.

Every formulation maps the displacement ``u`` (reference coordinates) to the
3×3 displacement gradient ``∇u``; the small strain is ``sym ∇u`` and the
deformation gradient ``F = I + ∇u``.  Tension (extension) positive.

* ``plane_strain``: 2D mesh (x, y), u = (u_x, u_y); z out of plane, F_zz = 1.
* ``axisymmetric``: meridian mesh (r, z), u = (u_r, u_z), components ordered (r, z, θ).
* ``3d``: a solid, u = (u_x, u_y, u_z).
* ``layer``: 1D mesh across a plane-strain layer (the mesh coordinate is the
  reference depth ξ2), u = (u1, u2) functions of ξ2 only; the layer is
  unbounded along x1, so ∂/∂ξ1 = 0 (the kinematics (5.1) of the Hencky-cone
  seed: F = [[1, κχ, 0], [0, κ, 0], [0, 0, 1]]).
"""
from __future__ import annotations

import ufl


def plane_strain_gradient(u):
    """∇u of an in-plane displacement, 3×3 with a zero out-of-plane row and column."""
    g = ufl.grad(u)
    return ufl.as_matrix([[g[0, 0], g[0, 1], 0.0],
                          [g[1, 0], g[1, 1], 0.0],
                          [0.0, 0.0, 0.0]])


def layer_gradient(u):
    """∇u of a layer column: u(ξ2) = (u1, u2), derivatives along ξ2 only."""
    g = ufl.grad(u)   # 2×1 on an interval mesh
    return ufl.as_matrix([[0.0, g[0, 0], 0.0],
                          [0.0, g[1, 0], 0.0],
                          [0.0, 0.0, 0.0]])


def axisymmetric_gradient(u):
    """∇u in the component order (r, z, θ): the (r, z) block and the hoop strain u_r/r.

    Mesh coordinates (r, z), r ≥ 0 (quadrature points never sit on the axis);
    u = (u_r, u_z), no swirl.  The in-plane block plus a diagonal out-of-plane
    (hoop) component is the structure the Hencky strain of the models expects.
    """
    g = ufl.grad(u)
    r = ufl.SpatialCoordinate(u.ufl_function_space().mesh)[0]
    return ufl.as_matrix([[g[0, 0], g[0, 1], 0.0],
                          [g[1, 0], g[1, 1], 0.0],
                          [0.0, 0.0, u[0] / r]])


def solid_gradient(u):
    """∇u of a 3D displacement."""
    return ufl.grad(u)


GRADIENTS = {"plane_strain": plane_strain_gradient, "layer": layer_gradient,
             "axisymmetric": axisymmetric_gradient, "3d": solid_gradient}
"""Displacement gradient of each formulation (name -> function of the displacement).

A formulation whose F − I is nonlinear in the unknowns (e.g. a finite rotation
as unknown) is allowed: the residual tests the stress with the directional
derivative of this gradient, not with the gradient of the test function.
"""


def unit_weight(mesh):
    return 1.0


def axisymmetric_weight(mesh):
    """2πr: the reference volume of a ring per unit meridian area."""
    import math
    return 2 * math.pi * ufl.SpatialCoordinate(mesh)[0]


VOLUME_WEIGHTS = {"plane_strain": unit_weight, "layer": unit_weight,
                  "axisymmetric": axisymmetric_weight, "3d": unit_weight}
"""Reference volume element of each formulation per unit mesh measure (e.g. 2πR for axisymmetry)."""


def small_strain(grad_u):
    """ε = sym ∇u."""
    return ufl.sym(grad_u)


STRAINS = {name: (lambda u, g=g: small_strain(g(u))) for name, g in GRADIENTS.items()}
"""Small strain of each formulation (name -> function of the displacement)."""
