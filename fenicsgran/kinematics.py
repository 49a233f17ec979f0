"""Kinematics: displacement gradients embedded in 3×3 for each formulation.

Every formulation maps the displacement ``u`` (reference coordinates) to the
3×3 displacement gradient ``∇u``; the small strain is ``sym ∇u`` and the
deformation gradient ``F = I + ∇u``.  Tension (extension) positive.

* ``plane_strain``: 2D mesh (x, y), u = (u_x, u_y); z out of plane, F_zz = 1.
* ``axisymmetric``: meridian mesh (r, z), u = (u_r, u_z), components ordered (r, z, θ).
* ``3d``: a solid, u = (u_x, u_y, u_z).
* ``layer``: 1D mesh across a plane-strain layer (the mesh coordinate is the
  reference height ξ2 along the layer's normal: above the plane on the inclined plane,
  ξ2 ≤ 0 below the plate in the shear layer), u = (u1, u2) functions of ξ2 only; the layer is
  unbounded along x1, so ∂/∂ξ1 = 0 (the kinematics (5.1) of the Hencky-cone
  seed: F = [[1, κχ, 0], [0, κ, 0], [0, 0, 1]]).
"""

from __future__ import annotations

import ufl


def plane_strain_gradient(u):
    """∇u of an in-plane displacement, 3×3 with a zero out-of-plane row and column."""
    g = ufl.grad(u)
    return ufl.as_matrix([[g[0, 0], g[0, 1], 0.0], [g[1, 0], g[1, 1], 0.0], [0.0, 0.0, 0.0]])


def layer_gradient(u):
    """∇u of a layer column: u(ξ2) = (u1, u2), derivatives along ξ2 only."""
    g = ufl.grad(u)  # 2×1 on an interval mesh
    return ufl.as_matrix([[0.0, g[0, 0], 0.0], [0.0, g[1, 0], 0.0], [0.0, 0.0, 0.0]])


def axisymmetric_gradient(u):
    """∇u in the component order (r, z, θ): the (r, z) block and the hoop strain u_r/r.

    Mesh coordinates (r, z), r ≥ 0 (quadrature points never sit on the axis);
    u = (u_r, u_z), no swirl.  The in-plane block plus a diagonal out-of-plane
    (hoop) component is the structure the Hencky strain of the models expects.
    """
    g = ufl.grad(u)
    r = ufl.SpatialCoordinate(u.ufl_function_space().mesh)[0]
    return ufl.as_matrix([[g[0, 0], g[0, 1], 0.0], [g[1, 0], g[1, 1], 0.0], [0.0, 0.0, u[0] / r]])


def solid_gradient(u):
    """∇u of a 3D displacement."""
    return ufl.grad(u)


GRADIENTS = {
    "plane_strain": plane_strain_gradient,
    "layer": layer_gradient,
    "axisymmetric": axisymmetric_gradient,
    "3d": solid_gradient,
}
"""Displacement gradient of each formulation (name -> function of the displacement).

A formulation whose F − I is nonlinear in the unknowns (e.g. a finite rotation
as unknown) is allowed: the residual tests the stress with the directional
derivative of this gradient, not with the gradient of the test function.
"""


def unit_weight(mesh, u=None):
    """1: the reference volume per unit mesh measure of plane and solid formulations."""
    return 1.0


def axisymmetric_weight(mesh, u=None):
    """2πr: the reference volume of a ring per unit meridian area."""
    import math

    return 2 * math.pi * ufl.SpatialCoordinate(mesh)[0]


VOLUME_WEIGHTS = {
    "plane_strain": unit_weight,
    "layer": unit_weight,
    "axisymmetric": axisymmetric_weight,
    "3d": unit_weight,
}
"""Reference volume element of each formulation per unit mesh measure (e.g. 2πR for axisymmetry)."""


def small_strain(grad_u):
    """ε = sym ∇u."""
    return ufl.sym(grad_u)


STRAINS = {name: (lambda u, g=g: small_strain(g(u))) for name, g in GRADIENTS.items()}
"""Small strain of each formulation (name -> function of the displacement)."""


def azimuthal_shear_gradient(u):
    """∇u = F − I of a rotating radial column, components in the cylindrical bases (r, φ, z).

    1D mesh in the reference radius R > 0; u = (u_r, ψ, w): the radial
    displacement (m), the rotation angle (rad) and an axial-strain potential w
    (m) whose derivative is the axial strain of each ring, ε_z = dw/dR
    (F_zz = 1 + ε_z; a per-ring generalized plane strain).  Taking ε_z as a
    derivative makes it discontinuous between cells, like the other strains, so
    that it can jump at a flow-zone boundary; w is fixed at one point (it only
    matters up to a constant) and its weak equation ∫ g dw̃/dR = 0 for all w̃,
    with both ends free, imposes the ring-wise axial condition g = 0 in the
    sense of the discontinuous strain space.  The material point (R, Φ, Z) goes
    to (R + u_r, Φ + ψ, (1 + ε_z) Z), so, with the current basis e_i at Φ + ψ
    and the reference basis E_I at Φ,

        F = [[1 + u_r', 0, 0], [(R + u_r) ψ', (R + u_r)/R, 0], [0, 0, 1 + w']]

    (′ = d/dR) — nonlinear in the unknowns (r ψ′).  For an isotropic model these
    components are those of a Cartesian F: F_cart = Q(Φ+ψ) F Q(Φ)ᵀ gives
    b_cart = Q b Qᵀ (so h, σᶜ rotate with Q); Ḟ_cart F_cart⁻¹ = Q̇Qᵀ + Q Ḟ F⁻¹ Qᵀ
    with Q̇Qᵀ antisymmetric, which drops out of e = sym(Ḟ F⁻¹) (the discrete
    (F − F_n)/Δt F_½⁻¹ in these components is objective for any rotation
    increment); and P_cart : δF_cart = P : δF + (J σ) : (QᵀδQ), the last term
    zero (J σ symmetric, QᵀδQ antisymmetric).
    """
    g = ufl.grad(u)  # 3×1 on an interval mesh
    R = ufl.SpatialCoordinate(u.ufl_function_space().mesh)[0]
    return ufl.as_matrix(
        [[g[0, 0], 0.0, 0.0], [(R + u[0]) * g[1, 0], u[0] / R, 0.0], [0.0, 0.0, g[2, 0]]]
    )


def azimuthal_shear_weight(mesh, u):
    """2πR/(1 + ε_z): a ring's reference volume per unit radial length and unit *current* height.

    The seed's Couette solution is independent of z: every ring has the same current
    height, so the virtual work is taken per unit current height (a ring of unit current
    height comes from the reference height 1/(1 + ε_z), ε_z = dw/dR of the displacement u).
    """
    import math

    R = ufl.SpatialCoordinate(mesh)[0]
    return 2 * math.pi * R / (1 + u[2].dx(0))


GRADIENTS["azimuthal_shear"] = azimuthal_shear_gradient
BLOCK_FORMULATIONS = frozenset({"plane_strain", "layer", "axisymmetric", "azimuthal_shear"})
"""Formulations whose F is an in-plane 2×2 block plus one diagonal out-of-plane stretch
(the Hencky strain then has a closed form in UFL; ``3d`` needs the quadrature-point one)."""
VOLUME_WEIGHTS["azimuthal_shear"] = azimuthal_shear_weight
STRAINS["azimuthal_shear"] = lambda u: small_strain(azimuthal_shear_gradient(u))
