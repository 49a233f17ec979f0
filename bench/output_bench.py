#!/usr/bin/env python3
"""Cost of the crash-safe field writes: RunWriter (a new XDMF/HDF5 pair per write, the XDMF index
replaced atomically, the writes merged into one HDF5 file at the end) against one XDMF file kept
open for the whole run (the unsafe way), on the biaxial fields.

    bench/output_bench.py [--size 0.013] [--writes 10] [--json out.json]
    mpirun -n 2 .venv/bin/python bench/output_bench.py

Prints the time per write of both (max over ranks, min over 3 repeats), their ratio, and the
merge at the end of the run per write.
"""

from __future__ import annotations

import argparse
import json
import os
import tempfile
import time


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    p.add_argument(
        "--size", type=float, default=0.013, help="biaxial mesh.size, m (0.013: ~113k dofs)"
    )
    p.add_argument("--writes", type=int, default=10)
    p.add_argument("--json", help="write the measurements to this file")
    args = p.parse_args()
    from mpi4py import MPI
    from fenicsgran import compat, registry
    from fenicsgran.config import load_config
    from fenicsgran.output import RunWriter
    from fenicsgran.simulation import Simulation

    comm = MPI.COMM_WORLD
    cfg = load_config("biaxial", overrides=[f"mesh.size={args.size}"])
    sim = Simulation(cfg, registry.build_problem(cfg, comm), comm)
    tmp = comm.bcast(
        tempfile.mkdtemp(prefix="fenicsgran-output-bench-") if comm.rank == 0 else None
    )

    def timed(fn):
        comm.Barrier()
        t0 = time.perf_counter()
        fn()
        comm.Barrier()
        return comm.allreduce(time.perf_counter() - t0, op=MPI.MAX)

    merges = []

    def safe():
        writer = RunWriter(os.path.join(tmp, "safe"), "biaxial", comm)
        writer.write_fields(sim, 0.0)
        seconds = timed(
            lambda: [writer.write_fields(sim, float(k)) for k in range(1, args.writes + 1)]
        )
        merges.append(timed(writer.close))
        return seconds

    def kept_open():
        writer = RunWriter(os.path.join(tmp, "open"), "biaxial", comm)
        xdmf = compat.xdmf_file(comm, os.path.join(tmp, "open", "plain.xdmf"), "w")
        xdmf.write_mesh(sim.mesh)

        def write(t):  # the same output functions, written through one open file
            writer.write_fields_to(xdmf, sim, t)

        write(0.0)  # set-up outside the timing, as safe() does

        seconds = timed(lambda: [write(float(k)) for k in range(1, args.writes + 1)])
        xdmf.close()
        return seconds

    t_safe = min(safe() for _ in range(3)) / args.writes
    t_open = min(kept_open() for _ in range(3)) / args.writes
    result = {
        "dofs": sim.n_dofs,
        "ranks": comm.size,
        "fields": 1 + len(sim.field_names),
        "t_write_safe": t_safe,
        "t_write_kept_open": t_open,
        "ratio": t_safe / t_open,
        "t_merge_per_write": min(merges) / (args.writes + 1),
    }
    if comm.rank == 0:
        print(
            f"{sim.n_dofs} dofs, {comm.size} rank(s), {result['fields']} fields per write: "
            f"crash-safe write {t_safe * 1e3:.1f} ms, file kept open {t_open * 1e3:.1f} ms, "
            f"ratio {result['ratio']:.2f}; the merge at the end "
            f"{result['t_merge_per_write'] * 1e3:.1f} ms per write"
        )
        if args.json:
            with open(args.json, "w") as fh:
                json.dump(result, fh, indent=1)


if __name__ == "__main__":
    main()
