"""The only module that knows dolfinx versions.

Supported: dolfinx 0.5.2 (Debian 12: PETSc 3.18, ufl 2022.2, basix 0.5) and
dolfinx 0.9.0 (Debian 13).  Every call whose name or signature differs between
the two lives here; the rest of the package calls these functions only.
"""

from __future__ import annotations

import numpy as np
import ufl
import basix
import dolfinx
from dolfinx import fem
import dolfinx.fem.petsc  # noqa: F401  (registers dolfinx.fem.petsc)

DOLFINX_VERSION = tuple(int(p) for p in dolfinx.__version__.split(".")[:2])
LEGACY = DOLFINX_VERSION < (0, 7)
"""True on dolfinx 0.5/0.6 (Debian 12), False on 0.9 (Debian 13)."""


def vector_space(mesh, degree: int, family: str = "Lagrange", dim: int | None = None):
    """Continuous vector Lagrange space of the given degree (dim defaults to gdim)."""
    dim = dim or mesh.geometry.dim
    if LEGACY:
        return fem.VectorFunctionSpace(mesh, (family, degree), dim=dim)
    return fem.functionspace(mesh, (family, degree, (dim,)))


def dg0_space(mesh, shape: tuple = ()):
    """Cellwise-constant space of values of the given shape (output of cell averages)."""
    if shape == ():
        return scalar_space(mesh, "DG", 0)
    if LEGACY:
        if len(shape) == 1:
            return fem.VectorFunctionSpace(mesh, ("DG", 0), dim=shape[0])
        return fem.TensorFunctionSpace(mesh, ("DG", 0), shape=shape)
    return fem.functionspace(mesh, ("DG", 0, shape))


def scalar_space(mesh, family: str, degree: int):
    """Scalar space, e.g. ("DG", 0) for cellwise output fields."""
    if LEGACY:
        return fem.FunctionSpace(mesh, (family, degree))
    return fem.functionspace(mesh, (family, degree))


def quadrature_space(mesh, degree: int, shape: tuple = ()):
    """Space of values at the quadrature points of the given degree ('default' scheme).

    Quadrature-point state (stress, plastic strain, hardening variables) lives in these.
    """
    cell = mesh.ufl_cell()
    if LEGACY:
        if shape == ():
            el = ufl.FiniteElement("Quadrature", cell, degree, quad_scheme="default")
        elif len(shape) == 1:
            el = ufl.VectorElement("Quadrature", cell, degree, dim=shape[0], quad_scheme="default")
        else:
            el = ufl.TensorElement("Quadrature", cell, degree, shape=shape, quad_scheme="default")
        return fem.FunctionSpace(mesh, el)
    import basix.ufl

    el = basix.ufl.quadrature_element(
        mesh.topology.cell_name(), value_shape=shape, scheme="default", degree=degree
    )
    return fem.functionspace(mesh, el)


def basix_cell(mesh):
    """The basix cell type of the mesh's cells."""
    return getattr(
        basix.CellType, mesh.topology.cell_type.name
    )  # basix 0.9 has no cell.string_to_type


def quadrature_points(mesh, degree: int) -> np.ndarray:
    """Reference-cell quadrature points of the 'default' scheme of the given degree."""
    points, _ = basix.make_quadrature(basix_cell(mesh), degree)
    return points


def quadrature_weights(mesh, degree: int) -> np.ndarray:
    """Reference-cell quadrature weights of the 'default' scheme of the given degree."""
    _, weights = basix.make_quadrature(basix_cell(mesh), degree)
    return weights


def create_matrix(form, mat_type: str | None = None):
    """An empty PETSc matrix with the sparsity of a compiled bilinear form.

    ``mat_type``: a PETSc matrix type (``"aij"``, ``"baij"``, ...), PETSc's default (AIJ) when
    None.  Passed by position: dolfinx 0.5 calls the argument ``mat_type``, 0.9 ``kind``
    (both take None for the default).
    """
    return fem.petsc.create_matrix(form, mat_type)


def petsc_vec(u: fem.Function):
    """The PETSc Vec wrapping a Function's dof array.

    On dolfinx 0.9 the Vec dies with the Function (``la.Vector.__del__`` destroys it):
    never call this on a temporary Function; use ``create_vec`` for a free-standing Vec.
    """
    return u.vector if LEGACY else u.x.petsc_vec


def create_vec(V):
    """A new (ghosted, zero) PETSc Vec with the dof layout of V, owned by the caller."""
    import dolfinx.la

    return dolfinx.la.create_petsc_vector(V.dofmap.index_map, V.dofmap.index_map_bs)


def apply_lifting(b, a, bcs, x0, alpha: float):
    """b -= alpha * A (g - x0) for the Dirichlet rows (Newton form of the lifting)."""
    if LEGACY:
        fem.petsc.apply_lifting(b, a, bcs=bcs, x0=x0, scale=alpha)
    else:
        fem.petsc.apply_lifting(b, a, bcs=bcs, x0=x0, alpha=alpha)


def set_bc(b, bcs, x0=None, alpha: float = 1.0):
    """b[dofs] = alpha (g − x0) on the Dirichlet rows."""
    if LEGACY:
        fem.petsc.set_bc(b, bcs, x0=x0, scale=alpha)
    else:
        fem.petsc.set_bc(b, bcs, x0=x0, alpha=alpha)


def eval_expression(expr: fem.Expression, mesh, cells: np.ndarray) -> np.ndarray:
    """Evaluate a compiled expression on cells: shape (len(cells), points * value_size)."""
    if LEGACY:
        return expr.eval(cells)
    return expr.eval(mesh, cells)


def cell_dofs(V) -> np.ndarray:
    """(num_cells, dofs_per_cell) block-dof indices of every local cell (owned and ghost)."""
    dm = V.dofmap.list
    if LEGACY:
        n = V.mesh.topology.index_map(V.mesh.topology.dim)
        return dm.array.reshape(n.size_local + n.num_ghosts, -1)
    return np.asarray(dm)


def model_to_mesh(model, comm, rank: int, gdim: int):
    """gmsh model -> (mesh, cell_tags, facet_tags), distributed over comm."""
    from dolfinx.io import gmshio

    out = gmshio.model_to_mesh(model, comm, rank, gdim=gdim)
    if hasattr(out, "mesh"):  # dolfinx >= 0.10 returns a MeshData
        return out.mesh, out.cell_tags, out.facet_tags
    return out[0], out[1], out[2]


def xdmf_file(comm, path: str, mode: str = "w"):
    """An XDMF/HDF5 file (``mode`` "w", "a" or "r"); a context manager."""
    from dolfinx.io import XDMFFile

    return XDMFFile(comm, path, mode)


def mesh_dim_entities(mesh, dim: int):
    """Create the connectivity needed to locate entities of dimension dim."""
    mesh.topology.create_connectivity(dim, mesh.topology.dim)
    mesh.topology.create_connectivity(mesh.topology.dim, dim)


def function_space_of(u):
    """The function space of a Function."""
    return u.function_space


def taylor_hood_space(mesh, extra_scalars: int = 0):
    """The Taylor–Hood pair (P2 vector velocity, P1 pressure) on a 2D mesh, as one mixed space,
    followed by ``extra_scalars`` more P1 scalar fields (e.g. a non-local pressure)."""
    cell = mesh.ufl_cell()
    gdim = mesh.geometry.dim
    if LEGACY:
        element = ufl.MixedElement([ufl.VectorElement("Lagrange", cell, 2, dim=gdim)]
                                   + [ufl.FiniteElement("Lagrange", cell, 1)] * (1 + extra_scalars))
        return fem.FunctionSpace(mesh, element)
    import basix.ufl
    name = mesh.topology.cell_name()
    element = basix.ufl.mixed_element([basix.ufl.element("Lagrange", name, 2, shape=(gdim,))]
                                      + [basix.ufl.element("Lagrange", name, 1)]
                                      * (1 + extra_scalars))
    return fem.functionspace(mesh, element)


def interpolation_points(V):
    """Reference points at which a space's interpolation evaluates expressions."""
    points = V.element.interpolation_points
    return points() if callable(points) else points


def interpolate_expression(f: fem.Function, expr) -> None:
    """f = the interpolant of a UFL expression (any space with point evaluations, e.g. DG1)."""
    f.interpolate(fem.Expression(expr, interpolation_points(f.function_space)))


def point_values(f: fem.Function, points: np.ndarray) -> np.ndarray:
    """Values of f at physical points (n, gdim): (n, value size), NaN where no cell holds the
    point; collective — every rank gets the values found by any rank."""
    from dolfinx import geometry
    mesh = f.function_space.mesh
    tdim = mesh.topology.dim
    pts = np.zeros((len(points), 3))
    pts[:, : points.shape[1]] = points
    if LEGACY:
        tree = geometry.BoundingBoxTree(mesh, tdim)
        candidates = geometry.compute_collisions(tree, pts)
    else:
        tree = geometry.bb_tree(mesh, tdim)
        candidates = geometry.compute_collisions_points(tree, pts)
    colliding = geometry.compute_colliding_cells(mesh, candidates, pts)
    size = int(np.prod(f.ufl_shape)) if f.ufl_shape else 1
    local = np.full((len(pts), size), np.nan)
    found, cells = [], []
    for i in range(len(pts)):
        links = colliding.links(i)
        if len(links):
            found.append(i)
            cells.append(links[0])
    if found:
        values = f.eval(pts[found], np.array(cells, dtype=np.int32))
        local[found] = np.asarray(values).reshape(len(found), -1)
    out = np.full_like(local, np.nan)
    for values in mesh.comm.allgather(local):
        hit = np.isfinite(values[:, 0])
        out[hit] = values[hit]
    return out
