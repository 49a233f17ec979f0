"""The unassembled Jacobian (PETSc MATIS, ``solver.jacobian_storage``) is the assembled one.

On 2 ranks, a non-symmetric P2 operator of a vector unknown on a box with ghost cells, with
Dirichlet conditions on all components of one face and on one component of another, both met
by the ranks' interface, so that some of their dofs are ghosts: the MATIS product equals the
BAIJ product to round-off, row by row.  dolfinx puts the unit diagonal of a Dirichlet row on
the ghosts of such a mesh too, so that without the owner rule of
:func:`fenicsgran.solver.owned_dirichlet_dofs` those rows would be off by a factor of 2 (the
test then fails with an error of 1.0).  The ranks did have Dirichlet dofs among their ghosts.
"""
import os
import subprocess

import pytest

SCRIPT = """
from mpi4py import MPI
import numpy as np
import ufl
import dolfinx.mesh
from dolfinx import fem
import dolfinx.fem.petsc
from petsc4py import PETSc
import fenicsgran  # noqa: F401
from fenicsgran import compat, solver

comm = MPI.COMM_WORLD
mesh = dolfinx.mesh.create_box(comm, [[0, 0, 0], [1, 1, 1]], [10, 10, 10],
                               dolfinx.mesh.CellType.tetrahedron,
                               ghost_mode=dolfinx.mesh.GhostMode.shared_facet)
V = compat.vector_space(mesh, 2)
u, v = ufl.TrialFunction(V), ufl.TestFunction(V)
eps = lambda w: ufl.sym(ufl.grad(w))
a = fem.form(ufl.inner(2 * eps(u) + ufl.div(u) * ufl.Identity(3), eps(v)) * ufl.dx
             + ufl.grad(u)[0, 1] * v[2] * ufl.dx)            # not symmetric
base = dolfinx.mesh.locate_entities_boundary(mesh, 2, lambda x: np.isclose(x[2], 0.0))
side = dolfinx.mesh.locate_entities_boundary(mesh, 2, lambda x: np.isclose(x[0], 1.0))
Vz, _ = V.sub(2).collapse()
bcs = [fem.dirichletbc(np.zeros(3, dtype=PETSc.ScalarType),
                       fem.locate_dofs_topological(V, 2, base), V),
       fem.dirichletbc(fem.Function(Vz), fem.locate_dofs_topological((V.sub(2), Vz), 2, side),
                       V.sub(2))]
B = compat.create_matrix(a, "baij")
fem.petsc.assemble_matrix(B, a, bcs=bcs)
B.assemble()
A = solver.unassembled_matrix(V, comm)
rows = solver.owned_dirichlet_dofs(V, bcs)[:, None]
for _ in range(2):                          # a second assembly into the same matrix, as Newton does
    A.zeroEntries()
    solver.assemble_unassembled(A, a, bcs, rows)
    A.assemble()
x = B.createVecRight()
lo, hi = x.getOwnershipRange()
x.setArray(np.sin(0.37 * np.arange(lo, hi)) + 0.5)
yb, ya = B.createVecLeft(), B.createVecLeft()
B.mult(x, yb)
A.mult(x, ya)
n_owned = V.dofmap.index_map.size_local * V.dofmap.index_map_bs
ghost_bc = sum(int((np.asarray(bc.dof_indices()[0]) >= n_owned).sum()) for bc in bcs)
err = float(np.abs(ya.array - yb.array).max() / np.abs(yb.array).max())
out = comm.gather((A.getType(), err, ghost_bc, len(rows)), root=0)
if comm.rank == 0:
    for t, e, g, r in out:
        print(f"{t} {e:.3e} {g} {r}")
"""


@pytest.mark.mpi
def test_unassembled_jacobian_multiplies_as_the_assembled_one(mpirun_cmd, python_exe, tmp_path):
    script = tmp_path / "matis.py"
    script.write_text(SCRIPT)
    env = dict(os.environ, OMP_NUM_THREADS="1")
    proc = subprocess.run([*mpirun_cmd, "2", python_exe, str(script)], env=env,
                          capture_output=True, text=True, timeout=300)
    assert proc.returncode == 0, proc.stdout + proc.stderr
    ranks = [line.split() for line in proc.stdout.strip().splitlines()]
    assert len(ranks) == 2, proc.stdout
    for kind, err, ghost_bc, owned_bc in ranks:
        assert kind == "is"
        assert float(err) < 1e-12
        assert int(owned_bc) > 0
    assert sum(int(r[2]) for r in ranks) > 0     # Dirichlet dofs among the ghosts
