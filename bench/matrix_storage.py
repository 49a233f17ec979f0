#!/usr/bin/env python3
"""Matrix assembly per cell: AIJ against BAIJ storage, cheap against costly cell kernels.

Run under MPI (``mpirun -n P python bench/matrix_storage.py``).  Assembles, on a box of
6 n³ P2 tetrahedra (vector unknown, block size 3), the matrix of 3D linear elasticity with the
Dirichlet rows of one face (``assemble_matrix`` with ``bcs``, then the final assembly: what
the solver's Jacobian assembly does) into a PETSc matrix of each ``--mat-types``, and the
matching vector (the same cells and quadrature, no matrix).  Two kernels:

* ``cheap``: the constant elastic stiffness, quadrature degree 2 (the cost of the solver's
  P2 plastic tangent at its default quadrature degree is of this order);
* ``costly``: the same form times 1 + |∇w|² with a coefficient w, quadrature degree 8.

Prints per rank and in total the time and the µs per cell of each storage; the total over the
ranks against the 1-rank total is the extra cost of the parallel insertion.  ``--json``
writes the numbers.  Run on an idle machine (``--wait-idle``, as the other benches).

Example::

    python bench/matrix_storage.py --cells-per-side 16
    mpirun -n 2 python bench/matrix_storage.py --cells-per-side 16 --json storage_np2.json
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import time

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from biaxial_bench import _idle_check_on_ranks  # noqa: E402


def _forms(box, kernel: str):
    """(bilinear form, linear form, space) of the ``cheap`` or ``costly`` elasticity kernel."""
    import ufl
    from dolfinx import fem
    from fenicsgran import compat

    V = compat.vector_space(box, 2)
    u, v = ufl.TrialFunction(V), ufl.TestFunction(V)
    w = fem.Function(V)
    w.x.array[:] = 0.01

    def stress(e):   # λ = 2μ = 1 (the numbers do not matter, the kernel's size does)
        return 2.0 * e + ufl.tr(e) * ufl.Identity(3)

    eps_u, eps_v, eps_w = (ufl.sym(ufl.grad(f)) for f in (u, v, w))
    if kernel == "cheap":
        dx = ufl.dx(metadata={"quadrature_degree": 2})
        return (fem.form(ufl.inner(stress(eps_u), eps_v) * dx),
                fem.form(ufl.inner(stress(eps_w), eps_v) * dx), V)
    k = 1.0 + ufl.inner(ufl.grad(w), ufl.grad(w))
    dx = ufl.dx(metadata={"quadrature_degree": 8})
    return (fem.form(k * ufl.inner(stress(eps_u), eps_v) * dx),
            fem.form(k * ufl.inner(stress(eps_w), eps_v) * dx), V)


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    p.add_argument("--cells-per-side", type=int, default=16, help="n: 6 n³ tetrahedra")
    p.add_argument("--repeats", type=int, default=5)
    p.add_argument("--kernels", default="cheap,costly")
    p.add_argument("--mat-types", default="aij,baij")
    p.add_argument("--json")
    p.add_argument("--wait-idle", type=float, default=60.0,
                   help="wait up to this many s for the other processes to leave the cores idle")
    args = p.parse_args(argv)

    from mpi4py import MPI
    import numpy as np
    from petsc4py import PETSc
    from dolfinx import fem, mesh
    import dolfinx.fem.petsc  # noqa: F401
    from fenicsgran import compat

    comm = MPI.COMM_WORLD
    busy = _idle_check_on_ranks(comm, args.wait_idle)
    n = args.cells_per_side
    box = mesh.create_box(comm, [[0.0, 0.0, 0.0], [1.0, 1.0, 1.0]], [n, n, n],
                          mesh.CellType.tetrahedron)
    cells = box.topology.index_map(3).size_local
    bottom = mesh.locate_entities_boundary(box, 2, lambda x: np.isclose(x[2], 0.0))

    def timed(f):
        f()   # warm-up: JIT, first insertion
        comm.Barrier()
        t0 = time.perf_counter()
        for _ in range(args.repeats):
            f()
        return (time.perf_counter() - t0) / args.repeats

    results = {}
    for kernel in args.kernels.split(","):
        a, L, V = _forms(box, kernel)
        dofs = fem.locate_dofs_topological(V, 2, bottom)
        bcs = [fem.dirichletbc(np.zeros(3, dtype=PETSc.ScalarType), dofs, V)]
        b = fem.petsc.create_vector(L)

        def vector():
            with b.localForm() as local:
                local.set(0.0)
            fem.petsc.assemble_vector(b, L)

        row = {"vector": timed(vector)}
        for mat_type in args.mat_types.split(","):
            A = compat.create_matrix(a, mat_type)

            def matrix():
                A.zeroEntries()
                fem.petsc.assemble_matrix(A, a, bcs=bcs)
                A.assemble()

            row[mat_type] = timed(matrix)
        results[kernel] = row
    gathered = comm.gather((cells, results), root=0)
    if comm.rank != 0:
        return 0
    total_cells = sum(c for c, _ in gathered)
    dofs = V.dofmap.index_map.size_global * V.dofmap.index_map_bs
    out = {"ranks": comm.size, "cells_per_side": n, "dofs": dofs,
           "cells_per_rank": [c for c, _ in gathered], "busy_cores_before": busy, "kernels": {}}
    print(f"{out['dofs']:,} dofs, {total_cells:,} cells on {comm.size} rank(s) "
          f"{out['cells_per_rank']}, busy {busy}")
    print("| kernel | assembly | s per rank | s in total | µs per cell (total) |")
    print("|---|---|---|---|---|")
    for kernel in results:
        out["kernels"][kernel] = {}
        for what in results[kernel]:
            per_rank = [r[kernel][what] for _, r in gathered]
            out["kernels"][kernel][what] = {"s_per_rank": per_rank, "s_total": sum(per_rank),
                                            "us_per_cell": 1e6 * sum(per_rank) / total_cells}
            print(f"| {kernel} | {what} | {' / '.join(f'{t:.3f}' for t in per_rank)} | "
                  f"{sum(per_rank):.3f} | {1e6 * sum(per_rank) / total_cells:.2f} |")
    if args.json:
        os.makedirs(os.path.dirname(os.path.abspath(args.json)), exist_ok=True)
        with open(args.json, "w") as f:
            json.dump(out, f, indent=1)
    return 0


if __name__ == "__main__":
    sys.exit(main())
