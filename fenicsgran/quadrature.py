"""Quadrature-point state: named functions on quadrature spaces, and the 3D Hencky strain there.

State (stresses, plastic strains, hardening variables) lives at the quadrature
points of the forms' explicit degree (never in interpolated fields).
:class:`QuadratureData` owns those functions and their dof maps: problems take
owned-cell values for observables (reducing over ranks themselves), the writer
takes per-cell values for its cell averages.  :class:`QuadratureLogStrain`
supplies Hencky's strain of a general 3D F, exact in the residual and the
tangent, re-linearized at every Newton iterate.
"""

from __future__ import annotations

import numpy as np
import ufl
from dolfinx import fem

from fenicsgran import compat
from fenicsgran.materials.log_strain import hencky_strain_and_derivative
from fenicsgran.schema import ConfigError


def _shape_of(expr) -> tuple:
    return tuple(expr.ufl_shape)


class QuadratureData:
    """A set of named quadrature-point functions on one mesh and quadrature degree.

    The rule must have positive weights: state at a point of negative weight enters the
    residual with the opposite sign, so that its plastic dissipation releases energy (basix
    0.5's 'default' tetrahedron rules of degree 3, 7 and 8 have one).  It must also be of at
    least ``min_degree``, the degree that integrates the forms' elastic stiffness exactly: for
    displacements of degree p the strain has degree p − 1 and the stiffness integrand 2(p − 1)
    (:func:`fenicsgran.config.min_stiffness_degree`; the solid driver's configuration is
    refused for it before any mesh is built).  A lower rule can leave zero-energy modes beyond
    the rigid motions (P2 with one point per cell: 66 on a 4 × 4 square mesh, where 3 are
    rigid; P3 with the degree-2 rule: 58), and never integrates the stiffness exactly.  In
    either case a :class:`ConfigError` names the degrees that can be used, up to
    ``max_degree`` (the configuration's bound) when it is given.
    """

    def __init__(self, mesh, degree: int, min_degree: int = 1, max_degree: float | None = None):
        self.mesh, self.degree = mesh, degree
        self.points = compat.quadrature_points(mesh, degree)
        self.weights = compat.quadrature_weights(mesh, degree)
        """Reference-cell quadrature weights of the points (sum: the reference cell's measure)."""
        if degree < min_degree or np.any(self.weights <= 0.0):
            top = max(degree, min_degree) + 2
            if max_degree is not None:  # the configuration's bound on mesh.quadrature_degree
                top = min(top, int(max_degree))
            good = [d for d in range(max(1, min_degree), top + 1)
                    if np.all(compat.quadrature_weights(mesh, d) > 0.0)]
            why = (f"is below {min_degree}, the degree of the elastic stiffness's integrand: "
                   "it does not integrate the stiffness exactly and can leave zero-energy "
                   "modes (hourglassing)" if degree < min_degree
                   else f"has a weight <= 0 ({self.weights.min():.4g}) on this "
                        f"{mesh.topology.cell_type.name} mesh, on which the quadrature-point "
                        "state would enter the residual with the wrong sign")
            raise ConfigError(f"mesh.quadrature_degree = {degree}: the quadrature rule {why}; "
                              f"use one of {good}")
        self.nqp = self.points.shape[0]
        imap = mesh.topology.index_map(mesh.topology.dim)
        self.n_owned = imap.size_local
        self.cells = np.arange(imap.size_local + imap.num_ghosts, dtype=np.int32)
        self.functions: dict[str, fem.Function] = {}
        self._spaces: dict[tuple, object] = {}
        self._dofs: dict[tuple, np.ndarray] = {}

    def space(self, shape: tuple):
        """The quadrature space of values of the given shape (made once)."""
        if shape not in self._spaces:
            Q = compat.quadrature_space(self.mesh, self.degree, shape)
            self._spaces[shape] = Q
            self._dofs[shape] = compat.cell_dofs(Q)
        return self._spaces[shape]

    def add(self, name: str, shape: tuple) -> fem.Function:
        """A new named function of the given shape, kept in :attr:`functions`."""
        f = fem.Function(self.space(shape), name=name)
        self.functions[name] = f
        return f

    def add_fields(self, fields: dict) -> None:
        """Add a function per named UFL expression, of the expression's shape."""
        for name, expr in fields.items():
            self.add(name, tuple(ufl.as_ufl(expr).ufl_shape))

    def assign(self, name: str, values: np.ndarray) -> None:
        """Set a named function from per-cell values of shape (cells, nqp * value_size)."""
        self.set_values(self.functions[name], values)

    def set_values(self, f: fem.Function, values: np.ndarray) -> None:
        """Set a function on one of these spaces from values at all local cells' points."""
        shape = tuple(f.ufl_shape)
        bs = int(np.prod(shape)) if shape else 1
        dofs = self._dofs[shape]
        f.x.array.reshape(-1, bs)[dofs.ravel()] = values.reshape(-1, bs)

    def owned(self, name: str) -> np.ndarray:
        """Values at the owned cells' quadrature points: (owned cells * nqp, *shape)."""
        f = self.functions[name]
        shape = tuple(f.ufl_shape)
        bs = int(np.prod(shape)) if shape else 1
        dofs = self._dofs[shape][: self.n_owned]
        return f.x.array.reshape(-1, bs)[dofs.ravel()].reshape((-1,) + shape)

    def evaluate(self, expr, owned_only: bool = True) -> np.ndarray:
        """Evaluate a UFL expression at the quadrature points (owned cells by default)."""
        e = fem.Expression(expr, self.points)
        cells = self.cells[: self.n_owned] if owned_only else self.cells
        shape = _shape_of(expr)
        return compat.eval_expression(e, self.mesh, cells).reshape((-1,) + shape)

    def point_volumes(self, weight=1.0) -> np.ndarray:
        """Volume (area in 2D, m² or m³) of each owned cell's quadrature points: |det J| × the
        reference weight, times ``weight`` (a UFL factor, e.g. r in axisymmetry)."""
        detJ = abs(ufl.JacobianDeterminant(self.mesh))
        return (self.evaluate(detJ * weight).reshape(-1, self.nqp) * self.weights).ravel()

    def constant_values(self, expr) -> np.ndarray:
        """The values at all local cells' points, (cells, nqp * value size), of an expression
        that UFL folded to a constant (no domain)."""
        shape = _shape_of(expr)
        value = np.zeros(shape) if shape else np.full((), float(expr))
        return np.tile(np.ravel(value), (len(self.cells), self.nqp))

    def compile_together(self, exprs: dict) -> "StateExpressions":
        """Named UFL expressions compiled as one kernel (:class:`StateExpressions`) for
        :meth:`commit`."""
        return StateExpressions(self, exprs)

    def commit(self, state: "StateExpressions") -> None:
        """Evaluate the expressions (:meth:`compile_together`) on all local cells and assign
        them to the functions of the same names — all evaluated before any is assigned."""
        for name, vals in state.evaluate(self.mesh, self.cells).items():
            self.assign(name, vals)

    def cell_values(self, name: str) -> np.ndarray:
        """Values of a named function at every local cell's points: (cells, nqp, value size)."""
        f = self.functions[name]
        shape = tuple(f.ufl_shape)
        bs = int(np.prod(shape)) if shape else 1
        dofs = self._dofs[shape]
        return f.x.array.reshape(-1, bs)[dofs.ravel()].reshape(len(dofs), self.nqp, bs)


class StateExpressions:
    """Named UFL expressions at the quadrature points, evaluated by one compiled kernel.

    The committed state of a step (new history variables and output fields) shares
    most of its work: every stress, plastic strain, friction or overstress of an elastoplastic
    material point comes out of the same return map.  Compiled one by one, each expression
    repeats that return map; stacked into one vector expression, the form compiler evaluates
    each common subexpression once per point.  (Measured on the 3D cylinder band case at
    253,665 dofs, 88 steps: the commit took 43 s of a 116 s loop compiled one by one.)
    Expressions that UFL folded to constants (no domain) are kept as arrays.
    """

    def __init__(self, qp: QuadratureData, exprs: dict):
        self.constants: dict[str, np.ndarray] = {}
        self.layout: list[tuple[str, int, int]] = []  # (name, first component, components)
        components = []
        for name, expr in exprs.items():
            expr = ufl.as_ufl(expr)
            if expr.ufl_domain() is None:
                self.constants[name] = qp.constant_values(expr)
                continue
            shape = _shape_of(expr)
            # row-major components: the block layout of a tensor-valued quadrature function
            parts = [expr[idx] for idx in np.ndindex(*shape)] if shape else [expr]
            self.layout.append((name, len(components), len(parts)))
            components += parts
        self.size = len(components)
        self.expression = (
            fem.Expression(ufl.as_vector(components), qp.points) if components else None
        )

    def evaluate(self, mesh, cells: np.ndarray) -> dict:
        """``{name: values}`` on the cells, each of shape (cells, points * value size)."""
        out = dict(self.constants)
        if self.expression is not None:
            values = compat.eval_expression(self.expression, mesh, cells)
            values = values.reshape(len(cells), -1, self.size)
            for name, first, n in self.layout:
                out[name] = values[:, :, first:first + n].reshape(len(cells), -1)
        return out


class QuadratureLogStrain:
    """Hencky's h(F) of a general 3D F at the quadrature points, exact in residual and tangent.

    UFL has no closed form of ln √b that is differentiable at repeated
    eigenvalues (Cardano's eigenvalues are not), so h enters the forms as its
    linearization about the current iterate F_k,

        h(F) ≈ h_k + ∂h/∂F|_k : (F − F_k),

    with h_k = h(F_k) from the divided-difference form (2.9) and ∂h/∂F|_k from
    the Daleckii–Krein formula (:mod:`fenicsgran.materials.log_strain`),
    stored in quadrature functions and recomputed by :meth:`update` every time
    the solver sets a new iterate (``NonlinearSolver.before_assembly``).  At
    F = F_k the expression *is* h(F_k) and its UFL derivative *is* ∂h/∂F|_k, so
    the residual is exact and Newton keeps the consistent tangent.
    """

    def __init__(self, qp: QuadratureData, Fdef, u: fem.Function):
        self.qp, self.u = qp, u
        self._u_at = None  # the displacement of the stored linearization
        self.h = fem.Function(qp.space((3, 3)), name="hencky_strain_at_iterate")
        self.dh_dF = fem.Function(qp.space((9, 9)), name="hencky_tangent_at_iterate")
        self.F_k = fem.Function(qp.space((3, 3)), name="deformation_gradient_at_iterate")
        self._F_expr = fem.Expression(Fdef, qp.points)

    def expression(self, F):
        """The UFL h(F) (3×3) linearized about the stored iterate."""
        dF = F - self.F_k
        inc = ufl.dot(self.dh_dF, ufl.as_vector([dF[i, j] for i in range(3) for j in range(3)]))
        return self.h + ufl.as_matrix([[inc[3 * i + j] for j in range(3)] for i in range(3)])

    def update(self) -> None:
        """Re-linearize at the current displacement (all local cells, ghosts included).

        SNES evaluates the residual and then the Jacobian at the same iterate: the
        second call finds the stored displacement unchanged and does nothing.
        """
        if self._u_at is not None and np.array_equal(self._u_at, self.u.x.array):
            return
        self._u_at = self.u.x.array.copy()
        qp = self.qp
        F = compat.eval_expression(self._F_expr, qp.mesh, qp.cells).reshape(-1, 3, 3)
        with np.errstate(all="ignore"):  # an inverted trial iterate gives NaN: SNES rejects it
            h, dh = hencky_strain_and_derivative(F)
        for f, values in ((self.F_k, F), (self.h, h), (self.dh_dF, dh)):
            qp.set_values(f, values)
