"""The quadrature-point Hencky strain of the 3D formulation inside the finite element forms.

``QuadratureLogStrain`` enters the residual as h_k + ∂h/∂F|_k : (F − F_k),
re-linearized at every iterate.  Checked on a tetrahedral box under
homogeneous deformations x = F X (u interpolated exactly by P1): the form
value is h(F) of the matrix logarithm, and the UFL derivative of the
functional Π(u) = ∫ h(F(u)) : A dX equals a central difference of Π — with
the re-linearization at the perturbed states — at F = I (triple eigenvalue),
at a uniaxial stretch (double eigenvalue) and at a rotated large shear.
"""
import numpy as np
import pytest
import scipy.linalg
import ufl
from dolfinx import fem, mesh as dmesh
from mpi4py import MPI

from fenicsgran import compat
from fenicsgran.quadrature import QuadratureData, QuadratureLogStrain

A = np.array([[0.3, -1.2, 0.5], [0.7, 2.0, -0.4], [0.1, 0.9, -1.5]])
"""A fixed non-symmetric weight: Π sees every component of h."""

STATES = {
    "rest": np.eye(3),
    "uniaxial": np.diag([1.0, 1.0, 0.85]),
    "rotated_shear": scipy.linalg.expm(np.array([[0, -0.4, 0.2], [0.4, 0, -0.6], [-0.2, 0.6, 0]]))
    @ np.array([[1.0, 1.5, 0.0], [0.0, 1.1, 0.2], [0.0, 0.0, 0.95]]),
}


def build():
    msh = dmesh.create_box(MPI.COMM_WORLD, [np.zeros(3), np.ones(3)], [2, 2, 2],
                           dmesh.CellType.tetrahedron)
    V = compat.vector_space(msh, 1)
    u = fem.Function(V)
    qp = QuadratureData(msh, 2)
    F = ufl.Identity(3) + ufl.grad(u)
    log_strain = QuadratureLogStrain(qp, F, u)
    dx = ufl.Measure("dx", domain=msh,
                     metadata={"quadrature_degree": 2, "quadrature_scheme": "default"})
    return msh, V, u, qp, F, log_strain, dx


def set_homogeneous(u, F):
    u.interpolate(lambda X: (F - np.eye(3)) @ X)
    u.x.scatter_forward()


def total(form, comm):
    return comm.allreduce(fem.assemble_scalar(fem.form(form)), op=MPI.SUM)


@pytest.mark.parametrize("state", STATES)
def test_form_value_is_the_matrix_logarithm(state):
    msh, V, u, qp, F, log_strain, dx = build()
    Fh = STATES[state]
    set_homogeneous(u, Fh)
    log_strain.update()
    h = qp.evaluate(log_strain.expression(F))
    ref = 0.5 * scipy.linalg.logm(Fh @ Fh.T).real
    assert np.allclose(h, ref, rtol=0, atol=1e-12)


@pytest.mark.parametrize("state", STATES)
def test_tangent_of_the_forms_matches_finite_differences(state):
    msh, V, u, qp, F, log_strain, dx = build()
    Fh = STATES[state]
    Pi = ufl.inner(log_strain.expression(F), ufl.as_matrix(A.tolist())) * dx
    w = fem.Function(V)
    rng = np.random.default_rng(3)
    w.x.array[:] = rng.standard_normal(w.x.array.size)
    w.x.scatter_forward()
    set_homogeneous(u, Fh)
    base = u.x.array.copy()
    log_strain.update()
    directional = total(ufl.derivative(Pi, u, w), msh.comm)
    eps = 1e-6
    values = []
    for sign in (1, -1):
        u.x.array[:] = base + sign * eps * w.x.array
        log_strain.update()
        values.append(total(Pi, msh.comm))
    fd = (values[0] - values[1]) / (2 * eps)
    assert abs(directional) > 1e-3            # a non-trivial direction
    assert directional == pytest.approx(fd, rel=1e-7, abs=1e-9)
