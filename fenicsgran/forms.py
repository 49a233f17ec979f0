"""UFL forms shared by the drivers and the problems: stress measures, virtual work, inertia.

Total Lagrangian conventions of the solid driver (:mod:`fenicsgran.simulation`):
integrals over the reference configuration with the formulation's volume
weight (2πR in axisymmetry), the displacement gradient of the formulation
(:data:`fenicsgran.kinematics.GRADIENTS`), tension positive.
"""

from __future__ import annotations

import ufl


def first_piola(sigma, F):
    """P = J σ F⁻ᵀ (Pa per reference area) of the Cauchy stress σ at the deformation gradient F."""
    return ufl.det(F) * sigma * ufl.inv(F).T


def work_conjugate_stress(sim, sigma):
    """The stress the driver's virtual work tests: P of σ for a finite-strain model, σ itself
    for a small-strain one (whose gradient is linear in u)."""
    return first_piola(sigma, sim.Fdef) if sim.finite_strain else sigma


def internal_virtual_work(sim, sigma, w):
    """∫ S : δ(∇u)[w] dV₀ — the stress σ (Cauchy, 3×3) against the variation of the
    displacement gradient in the direction w, with S its work-conjugate measure
    (:func:`work_conjugate_stress`), per reference volume (N·m).

    With the driver's residual stress this is its internal virtual work; with
    the committed stress and w a unit displacement of a boundary's dofs it is
    the reaction (force, or torque for a rotation) on that boundary.
    """
    dgrad = ufl.derivative(sim.grad(sim.u), sim.u, w)
    return ufl.inner(work_conjugate_stress(sim, sigma), dgrad) * sim.volume_weight * sim.dx


def inertia_residual(sim, density, velocity_prev, v, switch=1.0):
    """∫ ρ0 a · v dV of the backward-Euler acceleration a = ((u − u_n)/Δt − v_n)/Δt (N·m).

    Total Lagrangian: ρ0 (kg/m³) per reference volume, the driver's volume
    weight (2πR in axisymmetry).  ``velocity_prev`` is v_n, the velocity of
    the last accepted step (a Function on the displacement space, kept by the
    problem); ``switch`` (0 or 1, e.g. a Constant) turns inertia on for a
    dynamic stage.  Integrated exactly for the displacement degree (2p), so
    the mass matrix is never rank-deficient.
    """
    accel = ((sim.u - sim.u_prev) / sim.dt - velocity_prev) / sim.dt
    dx = ufl.Measure("dx", domain=sim.mesh, metadata={"quadrature_degree": 2 * sim.problem.degree})
    return switch * density * ufl.inner(accel, v) * sim.volume_weight * dx


def isotropic_moduli(wave_modulus, poisson_ratio):
    """(K, G), Pa, of the isotropic elasticity with P-wave modulus M and Poisson ratio ν:
    G = M(1 − 2ν)/(2(1 − ν)), K = M(1 + ν)/(3(1 − ν))."""
    M, nu = float(wave_modulus), float(poisson_ratio)
    return M * (1 + nu) / (3 * (1 - nu)), M * (1 - 2 * nu) / (2 * (1 - nu))


def elastic_stiffness(sim, du, w, K=None, G=None):
    """∫ C:ε[du] : ε[w] dV₀ — the small-strain isotropic elastic stiffness (bulk K, shear G, Pa;
    default the material's, from its ``wave_modulus`` and ``poisson_ratio``) in the driver's
    formulation: its strain ε[w] = sym δ(∇u)[w] (the variation of the displacement gradient,
    taken at the current u — the reference state when built before the first step), volume
    weight and quadrature (N·m, bilinear in du, w).

    The preconditioning matrix of ``solver.linear_solver = "elastic_amg"``: symmetric positive
    definite once the Dirichlet conditions remove the rigid motions, and spectrally close to the
    consistent tangent while the material is elastic.
    """
    if K is None or G is None:
        K, G = isotropic_moduli(sim.material.wave_modulus, sim.material.poisson_ratio)

    def strain(x):
        return ufl.sym(ufl.derivative(sim.grad(sim.u), sim.u, x))

    eps = strain(du)
    I3 = ufl.Identity(3)
    sigma = 2 * G * (eps - ufl.tr(eps) / 3 * I3) + K * ufl.tr(eps) * I3
    return ufl.inner(sigma, strain(w)) * sim.volume_weight * sim.dx
