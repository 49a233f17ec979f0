"""Kinematics: small-strain tensors embedded in 3×3 for each formulation.

Plane strain (x, y in plane, z out of plane): ε_zz = ε_xz = ε_yz = 0, but the
constitutive law keeps σ_zz.  Tension (extension) positive.
"""
from __future__ import annotations

import ufl


def plane_strain_strain(u):
    """ε(u) = sym ∇u as a 3×3 tensor with zero out-of-plane row and column (plane strain)."""
    e = ufl.sym(ufl.grad(u))
    return ufl.as_matrix([[e[0, 0], e[0, 1], 0.0],
                          [e[1, 0], e[1, 1], 0.0],
                          [0.0, 0.0, 0.0]])


STRAINS = {"plane_strain": plane_strain_strain}
"""Strain operator of each formulation (name -> function of the displacement)."""
