#!/usr/bin/env python3
"""What two cores of this machine give over one, without MPI: the ceiling of a 2-rank speed-up.

Two independent processes run the same kernel at the same time; each reports its own time.
The throughput ratio 2 t_alone / t_together is 2 on two real cores, about 1.2–1.6 on two
hyperthreads of one core (what a virtual machine's "2 cores" may be), and below 2 when the
kernel is limited by the shared memory bandwidth.  Kernels:

* ``assembly``: the matrix of 3D linear elasticity, P2 tetrahedra, on a unit box (dolfinx,
  ``MPI.COMM_SELF``), the compute-bound work of a Jacobian assembly;
* ``triad``: a = b + s c on arrays of 32 MB each (numpy), memory-bandwidth bound.

A 2-rank run of the solver cannot speed up its assembly by more than the ``assembly`` ratio,
nor its vector operations and sparse products by more than the ``triad`` ratio.  Prints the
table and writes ``--json``.  Run it on an idle machine (``--wait-idle``, as the other benches).

Example::

    python bench/core_scaling.py --json results/bench/core_scaling.json
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import time

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from biaxial_bench import _busy_cores, _wait_idle  # noqa: E402

KERNELS = ("assembly", "triad")


def _assembly_kernel(cells_per_side: int):
    """A callable assembling the P2 elasticity matrix on a box of 6 n³ tetrahedra."""
    from mpi4py import MPI
    import ufl
    from dolfinx import fem, mesh
    import dolfinx.fem.petsc  # noqa: F401
    from fenicsgran import compat

    n = cells_per_side
    box = mesh.create_box(MPI.COMM_SELF, [[0.0, 0.0, 0.0], [1.0, 1.0, 1.0]], [n, n, n],
                          mesh.CellType.tetrahedron)
    V = compat.vector_space(box, 2)
    u, v = ufl.TrialFunction(V), ufl.TestFunction(V)
    lam, mu = 1.0, 1.0
    eps = ufl.sym(ufl.grad(u))
    a = fem.form(ufl.inner(2 * mu * eps + lam * ufl.tr(eps) * ufl.Identity(3),
                           ufl.sym(ufl.grad(v))) * ufl.dx)
    A = fem.petsc.create_matrix(a)

    def run():
        A.zeroEntries()
        fem.petsc.assemble_matrix(A, a)
        A.assemble()
    return run


def _triad_kernel(n: int = 4_000_000):
    import numpy as np
    b, c = np.random.default_rng(0).random((2, n))
    a = np.empty(n)

    def run():
        for _ in range(20):
            np.multiply(c, 3.0, out=a)
            np.add(a, b, out=a)
    return run


def worker(kernel: str, repeats: int, start_at: float, cells: int) -> None:
    """Set up the kernel, wait for the common start time, run it ``repeats`` times, print s."""
    run = _assembly_kernel(cells) if kernel == "assembly" else _triad_kernel()
    run()   # warm-up (JIT, first touch)
    while time.time() < start_at:
        time.sleep(0.01)
    t0 = time.perf_counter()
    for _ in range(repeats):
        run()
    print(json.dumps({"seconds": time.perf_counter() - t0}), flush=True)


def measure(kernel: str, nprocs: int, repeats: int, cells: int, lead: float) -> list:
    """Per-process times (s) of ``nprocs`` simultaneous workers."""
    start_at = time.time() + lead
    cmd = [sys.executable, os.path.abspath(__file__), "--worker", kernel, "--repeats",
           str(repeats), "--start-at", repr(start_at), "--cells", str(cells)]
    env = dict(os.environ, OMP_NUM_THREADS="1", OPENBLAS_NUM_THREADS="1")
    procs = [subprocess.Popen(cmd, stdout=subprocess.PIPE, text=True, env=env)
             for _ in range(nprocs)]
    times = []
    for p in procs:
        out, _ = p.communicate()
        if p.returncode != 0:
            raise RuntimeError(f"worker {kernel} failed (exit {p.returncode})")
        times.append(json.loads(out.strip().splitlines()[-1])["seconds"])
    return times


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    p.add_argument("--repeats", type=int, default=10, help="kernel calls per timing")
    p.add_argument("--cells", type=int, default=16,
                   help="box cells per side of the assembly kernel (6 n³ tetrahedra)")
    p.add_argument("--lead", type=float, default=20.0,
                   help="s given to the workers' set-up before the common start")
    p.add_argument("--json")
    p.add_argument("--wait-idle", type=float, default=120.0)
    p.add_argument("--worker", choices=KERNELS, help=argparse.SUPPRESS)
    p.add_argument("--start-at", type=float, default=0.0, help=argparse.SUPPRESS)
    args = p.parse_args(argv)
    if args.worker:
        worker(args.worker, args.repeats, args.start_at, args.cells)
        return 0
    if args.wait_idle > 0:
        _wait_idle(args.wait_idle)
    busy = _busy_cores()
    rows = {}
    for kernel in KERNELS:
        alone = measure(kernel, 1, args.repeats, args.cells, args.lead)[0]
        together = measure(kernel, 2, args.repeats, args.cells, args.lead)
        mean = sum(together) / 2
        rows[kernel] = {"alone_s": alone, "together_s": together,
                        "throughput_ratio": 2 * alone / mean}
    print(f"busy cores before the runs: {busy if busy is None else round(busy, 2)}")
    print("| kernel | 1 process (s) | 2 processes, each (s) | throughput ratio (2 = two cores) |")
    print("|---|---|---|---|")
    for kernel, r in rows.items():
        each = " / ".join(f"{t:.2f}" for t in r["together_s"])
        print(f"| {kernel} | {r['alone_s']:.2f} | {each} | {r['throughput_ratio']:.2f} |")
    if args.json:
        os.makedirs(os.path.dirname(os.path.abspath(args.json)), exist_ok=True)
        with open(args.json, "w") as fh:
            json.dump({"busy_cores": busy, "cells_per_side": args.cells,
                       "repeats": args.repeats, "kernels": rows}, fh, indent=2)
    return 0


if __name__ == "__main__":
    sys.exit(main())
