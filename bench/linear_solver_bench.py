#!/usr/bin/env python3
"""Linear solvers of the solid driver on a plastic load path: Newton and Krylov iterations, time.

Run under MPI (``mpirun -n P python bench/linear_solver_bench.py ...``).  One run of the
biaxial test or of the 3D cylinder on the material path of ``bench/biaxial_bench.py``
(constant-angle Nikolaevskii cone, φ = 30°, ψ = 0, H = 50 kPa, softening 2 MPa, E = 40 MPa,
p0 = 80 kPa): one nominal step from rest, one elastic jump to ``--start`` (axial strain), then
the adaptive steps of :class:`fenicsgran.simulation.Simulation` (cut on divergence) to
``--end``, which should cover first yield, the peak and the start of softening.  Prints and
writes (``--json``) the dofs, the linear solver and its KSP/PC, the measured steps and step
cuts, the Newton iterations (total, per plastic step), the Krylov iterations per Newton
iteration, the solve time per Newton iteration, the number of PC set-ups, the peak axial
stress over the measured steps and, for reference, one CG + GAMG elastic assemble-and-solve
(matrix and vector assembly, AMG set-up, CG to ``--elastic-rtol``; the least of 3 repeats
before the load path and 3 after it, each set with its own matrix and KSP; the JSON keeps
both sets' least, ``t_elastic_before`` and ``t_elastic_after``).

Example::

    mpirun -n 2 python bench/linear_solver_bench.py --problem cylinder --size 0.09 \\
        --set solver.linear_solver=elastic_amg --json out.json
"""

from __future__ import annotations

import argparse
import os
import sys
import time

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from biaxial_bench import (  # noqa: E402
    BASE_OVERRIDES,
    _idle_check_on_ranks,
    _homogeneous_yield_strain,
    write_json,
)


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    p.add_argument("--problem", choices=("biaxial", "cylinder"), default="biaxial")
    p.add_argument("--size", type=float, required=True, help="mesh.size, m")
    p.add_argument("--start", type=float, default=None,
                   help="axial strain after the elastic jump (default: just below the "
                        "plane-strain weak-zone yield; give it for the cylinder)")
    p.add_argument("--end", type=float, default=0.0058, help="axial strain at the end")
    p.add_argument("--elastic-rtol", type=float, default=1e-8)
    p.add_argument("--set", dest="overrides", action="append", default=[])
    p.add_argument("--json")
    p.add_argument("--wait-idle", type=float, default=120.0,
                   help="wait up to this many s for the other processes to leave the cores idle")
    args = p.parse_args(argv)

    from mpi4py import MPI

    import fenicsgran  # noqa: F401  (first: it pins OpenBLAS to one thread before PETSc loads it)
    from fenicsgran import environment
    from petsc4py import PETSc

    PETSc.Log.begin()
    import numpy as np
    import ufl
    from dolfinx import fem
    import dolfinx.fem.petsc  # noqa: F401

    from fenicsgran import compat, forms, timers
    from fenicsgran.config import load_config
    from fenicsgran.registry import build_problem
    from fenicsgran.simulation import Simulation
    from fenicsgran.solver import rigid_body_modes

    comm = MPI.COMM_WORLD
    busy_before = _idle_check_on_ranks(comm, args.wait_idle)

    def say(*a):
        if comm.rank == 0:
            print(*a, flush=True)

    def tmax(x):
        return comm.allreduce(x, op=MPI.MAX)

    extra = ["mesh.formulation=3d"] if args.problem == "cylinder" else []
    overrides = BASE_OVERRIDES + extra + [f"mesh.size={args.size}"] + args.overrides
    cfg = load_config(args.problem, overrides=overrides)
    problem = build_problem(cfg, comm)
    t0 = time.perf_counter()
    sim = Simulation(cfg, problem, comm)
    t_sim = tmax(time.perf_counter() - t0)
    problem.start(sim)
    solver = sim.solver
    ksp = solver.snes.getKSP()
    ld = cfg.loading
    rate = ld.axial_strain_rate
    ctrl = sim.step_controller()
    t_end = args.end / rate
    say(f"{args.problem} size {args.size}: {sim.n_dofs} dofs, {comm.size} rank(s), "
        f"{sim.linear_solver} ({ksp.getType()}/{ksp.getPC().getType()}, Jacobian "
        f"{solver.A.getType()}), forms+JIT+P "
        f"{t_sim:.2f} s")

    pcsetup = PETSc.Log.Event("PCSetUp")

    def attempt(dt):
        comm.Barrier()
        t = time.perf_counter()
        out = sim.step(dt)
        comm.Barrier()
        t = tmax(time.perf_counter() - t)
        rec = {"strain": rate * (sim.t if out.accepted else sim.t + dt), "dt": dt,
               "accepted": out.accepted, "newton": out.solve.iterations,
               "reason": out.solve.reason, "krylov": solver.snes.getLinearSolveIterations(),
               "time": t}
        if out.accepted:
            rec["axial_stress"] = problem.observe(sim)["axial_stress"]
            r = sim.qp.owned("plastic_strain_rate")
            rec["plastic"] = bool(comm.allreduce(float(np.max(r)) if r.size else 0.0,
                                                 op=MPI.MAX) > 0.0)
        return rec

    # ---------------------------------------------------------------- elastic CG + GAMG
    def elastic_reference():
        """Three CG + GAMG elastic assemble-and-solves on this mesh: [(s, CG its, reason)].

        Its matrix and KSP are made anew and destroyed after, so that the reference measured
        before the load path and the one after hold no memory of each other or of the path."""
        V = sim.V
        v, du = ufl.TestFunction(V), ufl.TrialFunction(V)
        a_form = fem.form(forms.elastic_stiffness(sim, du, v))
        L_form = fem.form(problem.external_work(v))
        A = fem.petsc.create_matrix(a_form)
        A.setNearNullSpace(rigid_body_modes(V))
        b = fem.petsc.create_vector(L_form)
        uel = fem.Function(V)  # keep: its Vec wraps the Function's array
        x = compat.petsc_vec(uel)
        eksp = PETSc.KSP().create(comm)
        eksp.setOptionsPrefix("lsb_elastic_")
        opts = PETSc.Options()
        for k, val in {"ksp_type": "cg", "ksp_rtol": args.elastic_rtol, "pc_type": "gamg",
                       "pc_gamg_coarse_eq_limit": 1000, "mg_levels_ksp_type": "chebyshev",
                       "mg_levels_pc_type": "jacobi"}.items():
            opts["lsb_elastic_" + k] = val
        eksp.setFromOptions()
        el = []
        for _ in range(3):
            comm.Barrier()
            t = time.perf_counter()
            A.zeroEntries()
            fem.petsc.assemble_matrix(A, a_form, bcs=sim.bcs)
            A.assemble()
            with b.localForm() as bl:
                bl.set(0.0)
            fem.petsc.assemble_vector(b, L_form)
            compat.apply_lifting(b, [a_form], [sim.bcs], x0=[], alpha=1.0)
            b.ghostUpdate(addv=PETSc.InsertMode.ADD, mode=PETSc.ScatterMode.REVERSE)
            compat.set_bc(b, sim.bcs)
            eksp.setOperators(A)
            eksp.solve(b, x)
            comm.Barrier()
            el.append((tmax(time.perf_counter() - t), eksp.getIterationNumber(),
                       int(eksp.getConvergedReason())))
        eksp.destroy()
        A.destroy()
        b.destroy()
        return el

    # warm-up: one nominal step (JIT, first factorization / AMG set-up), one elastic jump
    warm = [attempt(ctrl.next_dt(0.0, t_end))]
    start = args.start
    if start is None:
        e_weak = _homogeneous_yield_strain(
            sim.material, ld.confining_pressure,
            min(cfg.mesh.weak_zone_strength, 1.0) if cfg.mesh.weak_zone_size > 0 else 1.0)
        start = max(e_weak - 0.5 * rate * ctrl.dt_max, rate * sim.t)
    if start / rate > sim.t * (1 + 1e-12):
        warm.append(attempt(start / rate - sim.t))
    if not all(w["accepted"] for w in warm):
        raise RuntimeError(f"warm-up failed: {warm}")
    say("warm-up: " + ", ".join(f"{w['newton']} its {w['krylov']} krylov {w['time']:.2f} s"
                                for w in warm))

    el_before = elastic_reference()   # before the path's event baselines
    setups0 = pcsetup.getPerfInfo()["count"]
    kspsolve = PETSc.Log.Event("KSPSolve")
    names = ("solve", "residual assembly", "Jacobian assembly")
    timers0 = {k: timers.total(f"fenicsgran: {k}")[1] for k in names}
    kernels0 = timers.total("fenicsgran: Jacobian cell kernels")[1]
    ksp0 = kspsolve.getPerfInfo()["time"]
    pc0 = pcsetup.getPerfInfo()["time"]
    steps = []
    converged = True
    t_loop = time.perf_counter()
    while sim.t < t_end * (1 - 1e-12):
        rec = attempt(ctrl.next_dt(sim.t, t_end))
        steps.append(rec)
        if rec["accepted"]:
            ctrl.accepted(rec["newton"])
            say(f"  eps {rec['strain']:.4%} sigma {rec['axial_stress'] / 1e3:8.3f} kPa newton "
                f"{rec['newton']:2d} krylov {rec['krylov']:4d} {rec['time']:6.2f} s"
                f"{'' if rec['plastic'] else ' elastic'}")
        else:
            say(f"  eps {rec['strain']:.4%} NOT converged (reason {rec['reason']}, "
                f"{rec['newton']} its, {rec['krylov']} krylov); cut")
            if not ctrl.rejected():
                converged = False
                break
    t_loop = tmax(time.perf_counter() - t_loop)
    spent = {k: tmax(timers.total(f"fenicsgran: {k}")[1] - timers0[k]) for k in names}
    # per rank: the local cell kernels of the Jacobian (no messages) and the owned cells, to
    # tell a load imbalance from a communication cost
    kernels_per_rank = comm.allgather(timers.total("fenicsgran: Jacobian cell kernels")[1]
                                      - kernels0)
    cells_per_rank = comm.allgather(sim.mesh.topology.index_map(sim.mesh.topology.dim).size_local)
    spent["KSPSolve"] = tmax(kspsolve.getPerfInfo()["time"] - ksp0)
    spent["PCSetUp"] = tmax(pcsetup.getPerfInfo()["time"] - pc0)
    setups = comm.allreduce(pcsetup.getPerfInfo()["count"] - setups0, op=MPI.MAX)
    newton = sum(s["newton"] for s in steps)
    krylov = sum(s["krylov"] for s in steps)
    t_solve = spent["solve"]  # the SNES solves (assembly included; not the commit)
    ok = [s for s in steps if s["accepted"]]
    plastic = [s for s in ok if s["plastic"]]

    el_after = elastic_reference()
    t_el, el_its, el_reason = min(el_before + el_after)

    res = {
        "problem": args.problem, "size": args.size, "dofs": sim.n_dofs, "ranks": comm.size,
        "linear_solver": sim.linear_solver, "ksp": ksp.getType(), "pc": ksp.getPC().getType(),
        "jacobian": solver.A.getType(),
        "overrides": args.overrides, "start": start, "end": args.end,
        "jacobian_cell_kernels_s_per_rank": kernels_per_rank, "cells_per_rank": cells_per_rank,
        "converged": bool(converged and sim.t >= t_end * (1 - 1e-9)),
        "steps": len(ok), "plastic_steps": len(plastic),
        "cuts": len(steps) - len(ok), "newton": newton,
        "newton_per_plastic_step": (sum(s["newton"] for s in plastic) / len(plastic)
                                    if plastic else float("nan")),
        "max_newton": max((s["newton"] for s in ok), default=0),
        "krylov": krylov, "krylov_per_newton": krylov / newton if newton else float("nan"),
        "t_per_newton": t_solve / newton if newton else float("nan"),
        "t_loop": t_loop, "pc_setups": setups,
        "per_newton": {k: v / newton if newton else float("nan") for k, v in spent.items()},
        "peak_axial_stress": float(max((s["axial_stress"] for s in ok),
                                       default=float("nan"))),
        "t_elastic": t_el, "elastic_its": el_its, "elastic_reason": el_reason,
        "t_elastic_before": min(el_before)[0], "t_elastic_after": min(el_after)[0],
        "t_setup": t_sim, "steps_log": steps,
        "busy_cores_before": busy_before,  # cores used by other processes when it started
    }
    res["ratio"] = res["t_per_newton"] / t_el
    say(f"RESULT {args.problem} dofs {res['dofs']} ranks {comm.size} {sim.linear_solver} "
        f"{' '.join(args.overrides)}: converged {res['converged']} steps {res['steps']} "
        f"(plastic {res['plastic_steps']}) cuts {res['cuts']} newton {newton} "
        f"({res['newton_per_plastic_step']:.2f}/plastic step, max {res['max_newton']}) "
        f"krylov/newton {res['krylov_per_newton']:.1f} t/newton {res['t_per_newton']:.3f} s "
        f"(res {res['per_newton']['residual assembly']:.3f} jac "
        f"{res['per_newton']['Jacobian assembly']:.3f} ksp {res['per_newton']['KSPSolve']:.3f} "
        f"pcsetup {res['per_newton']['PCSetUp']:.3f}) "
        f"pc_setups {setups} peak {res['peak_axial_stress']:.6e} t_elastic {t_el:.3f} s "
        f"({el_its} its) ratio {res['ratio']:.2f}")
    res["linear_algebra"] = environment.linear_algebra_info()
    warning = environment.blas_warning(res["linear_algebra"])
    if comm.rank == 0 and warning:
        print(f"WARNING: {warning}; these timings are not representative", flush=True)
    if comm.rank == 0 and args.json:
        write_json(args.json, res)
    return 0


if __name__ == "__main__":
    sys.exit(main())
