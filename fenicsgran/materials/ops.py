"""Tensor-algebra backends so one constitutive update serves UFL forms and numpy.

A material writes its update once against the small vocabulary below; with
:data:`UFL` it becomes a UFL expression of the displacement (assembled at the
quadrature points, differentiated by ``ufl.derivative`` for the consistent
tangent), with :data:`NUMPY` it runs on arrays of shape ``(..., 3, 3)`` in the
material-point driver and the unit tests.  All tensors are 3×3 (plane strain
and axisymmetry keep their out-of-plane components); tension is positive.
"""
from __future__ import annotations

import numpy as np


class UFLOps:
    """Operations on UFL expressions (scalars and 3×3 tensors)."""

    name = "ufl"

    def __init__(self):
        import ufl
        self._ufl = ufl
        self.I = ufl.Identity(3)

    def tr(self, A):
        return self._ufl.tr(A)

    def dev(self, A):
        return A - self.tr(A) / 3 * self.I

    def inner(self, A, B):
        return self._ufl.inner(A, B)

    def sqrt(self, x):
        return self._ufl.sqrt(x)

    def exp(self, x):
        return self._ufl.exp(x)

    def scale(self, s, A):
        return s * A

    def where(self, cond, a, b):
        return self._ufl.conditional(cond, a, b)

    def gt(self, a, b):
        return self._ufl.gt(a, b)

    def le(self, a, b):
        return self._ufl.le(a, b)

    def And(self, a, b):
        return self._ufl.And(a, b)

    def maximum(self, a, b):
        return self._ufl.max_value(a, b)

    def ln(self, x):
        return self._ufl.ln(x)

    def det(self, A):
        return self._ufl.det(A)

    def inv(self, A):
        return self._ufl.inv(A)

    def transpose(self, A):
        return A.T

    def matmul(self, A, B):
        return self._ufl.dot(A, B)

    def comp(self, A, i, j):
        return A[i, j]

    def matrix(self, rows):
        return self._ufl.as_matrix(rows)

    def minimum(self, a, b):
        return self._ufl.min_value(a, b)


class NumpyOps:
    """The same operations on numpy arrays: scalars (...,), tensors (..., 3, 3)."""

    name = "numpy"
    I = np.eye(3)

    @staticmethod
    def tr(A):
        return np.trace(A, axis1=-2, axis2=-1)

    def dev(self, A):
        return A - self.scale(self.tr(A) / 3, self.I)

    @staticmethod
    def inner(A, B):
        return np.einsum("...ij,...ij->...", A, B)

    sqrt = staticmethod(np.sqrt)
    exp = staticmethod(np.exp)

    @staticmethod
    def scale(s, A):
        return np.asarray(s)[..., None, None] * A

    @staticmethod
    def where(cond, a, b):
        cond = np.asarray(cond)
        a, b = np.asarray(a), np.asarray(b)
        extra = max(a.ndim, b.ndim) - cond.ndim
        if extra > 0 and (a.shape[-2:] == (3, 3) or b.shape[-2:] == (3, 3)):
            cond = cond[(...,) + (None,) * extra]
        return np.where(cond, a, b)

    ln = staticmethod(np.log)
    det = staticmethod(np.linalg.det)
    inv = staticmethod(np.linalg.inv)
    matmul = staticmethod(np.matmul)

    @staticmethod
    def transpose(A):
        return np.swapaxes(A, -1, -2)

    @staticmethod
    def comp(A, i, j):
        return A[..., i, j]

    @staticmethod
    def matrix(rows):
        rows = [[np.asarray(x, dtype=float) for x in r] for r in rows]
        shape = np.broadcast_shapes(*[x.shape for r in rows for x in r])
        return np.stack([np.stack([np.broadcast_to(x, shape) for x in r], axis=-1) for r in rows],
                        axis=-2)

    gt = staticmethod(np.greater)
    le = staticmethod(np.less_equal)
    And = staticmethod(np.logical_and)
    maximum = staticmethod(np.maximum)
    minimum = staticmethod(np.minimum)


NUMPY = NumpyOps()


def ufl_ops() -> UFLOps:
    """The UFL backend (a fresh :class:`UFLOps`)."""
    return UFLOps()
