#!/usr/bin/env python3
"""Benchmark of the plane-strain biaxial problem: Newton iteration vs. linear elastic solve.

Prints, for each number of MPI ranks in ``--nprocs-list``:

* the number of dofs (P2 vector Lagrange on the unstructured specimen mesh);
* the Newton iterations of each measured (plastic) load step;
* ``t_newton``: the time of one Newton iteration (total time of the SNES solves
  of the plastic steps divided by their iterations; JIT compilation and the
  first factorization are excluded by warm-up steps);
* ``t_elastic``: one linear elastic assemble-and-solve on the same mesh, with
  the same quadrature degree, Dirichlet conditions, traction and linear solver
  (matrix + vector assembly with lifting/set_bc, fresh numeric factorization
  or GAMG setup, KSP solve; min over ``--repeats``);
* ``ratio = t_newton / t_elastic`` and the speed-up t(1 rank) / t(P ranks) of
  both, plus a breakdown of the Newton iteration (residual assembly, Jacobian
  assembly, linear solve, the rest of SNES) and the per-step commit (history
  and output fields evaluated at the quadrature points) and observables.

Targets (issue): ratio <= 1.5 and speed-up(2 ranks) >= 1.7 at >= 100k dofs.

Usage (serial; it re-launches itself under mpirun for each rank count)::

    bench/biaxial_bench.py [--size H] [--steps N] [--nprocs-list 1,2]
                           [--linear-solver mumps|gamg] [--json out.json]
                           [--set section.key=value ...]

The mpirun command is taken from ``$FENICSGRAN_MPIRUN`` or ``$MPIRUN``
(without ``-n``; the Makefile exports them), else ``mpirun`` with
``--allow-run-as-root`` (as root) and ``--oversubscribe`` (Open MPI).
Workers run as ``python -m mpi4py`` so an exception on one rank aborts all.

Load path: the constant-angle Nikolaevskii cone with adhesion softening of
tests/verification/test_biaxial_bands.py (φ = 30°, ψ = 0, H = 50 kPa, h_s =
2 MPa, E = 40 MPa, ν = 0.3, p0 = 80 kPa; 1 % axial strain in 50 nominal
steps).  Warm-up: one nominal step from rest (elastic, compiles and factors
for the first time), then one jump, still elastic, to just below the yield
strain of the weak zone (computed from the homogeneous elastic state).  The
measured steps start there with the nominal step size and the adaptive
controller of :class:`fenicsgran.simulation.Simulation` (cut on divergence),
i.e. they cover first yield, the peak and the softening branch, where the
shear band forms.
"""

from __future__ import annotations

import argparse
import json
import os
import shlex
import shutil
import subprocess
import sys
import tempfile
import time

# the material and load path of tests/verification/test_biaxial_bands.py (φ = 30°, ψ = 0)
BASE_OVERRIDES = [
    "material.variant=constant_angles",
    "material.phi_deg=30",
    "material.psi_deg=0",
    "material.H=50e3",
    "material.softening=2e6",
    "material.E=40e6",
    "material.nu=0.3",
    "loading.confining_pressure=80e3",
    "loading.axial_strain=0.01",
    "loading.steps=50",
    "output.xdmf_every=0",
    "output.plots=false",
]
DEFAULT_SIZE = 0.013  # ~113k dofs (P2); 0.04 gives ~12k
TARGET_RATIO = 1.5
TARGET_SPEEDUP = 1.7
TARGET_MIN_DOFS = 100_000

PETSC_EVENTS = (
    "SNESSolve",
    "SNESFunctionEval",
    "SNESJacobianEval",
    "SNESLineSearch",
    "KSPSetUp",
    "KSPSolve",
    "PCSetUp",
    "PCApply",
    "MatLUFactorSym",
    "MatLUFactorNum",
    "MatSolve",
    "MatAssemblyBegin",
    "MatAssemblyEnd",
)


def _parser():
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    p.add_argument(
        "--size",
        type=float,
        default=DEFAULT_SIZE,
        help=f"mesh.size, m (default {DEFAULT_SIZE}: >= 100k dofs)",
    )
    p.add_argument(
        "--steps", type=int, default=20, help="measured load steps after the warm-up (default 20)"
    )
    p.add_argument("--nprocs-list", default="1,2", help="comma-separated rank counts (default 1,2)")
    p.add_argument("--linear-solver", choices=("mumps", "gamg"), default="mumps")
    p.add_argument(
        "--repeats", type=int, default=3, help="repeats of the elastic solve (min taken)"
    )
    p.add_argument(
        "--start-strain",
        type=float,
        default=None,
        help="axial strain at the end of the warm-up (default: just below the weak-zone yield)",
    )
    p.add_argument(
        "--set",
        dest="overrides",
        action="append",
        default=[],
        metavar="SEC.KEY=VALUE",
        help="extra config override (repeatable), applied after the benchmark's own",
    )
    p.add_argument("--json", help="write all measurements to this file")
    p.add_argument("--timeout", type=float, default=1800.0, help="per-worker timeout, s")
    p.add_argument(
        "--wait-idle",
        type=float,
        default=120.0,
        help="wait up to this many s for other processes to leave the cores idle "
        "before each worker (default 120; 0: do not wait)",
    )
    p.add_argument(
        "--check",
        action="store_true",
        help="exit 1 if a target (ratio, speed-up at >= 100k dofs) is missed",
    )
    p.add_argument("--worker", action="store_true", help=argparse.SUPPRESS)
    p.add_argument("--result", help=argparse.SUPPRESS)
    return p


# =========================================================================== worker
def _homogeneous_yield_strain(material, p0, strength):
    """Axial strain (compression +) at which the homogeneous elastic plane-strain state yields.

    Smooth platens, lateral traction p0, ε_zz = 0: the elastic state is uniform
    until the first point yields; returns None when it never does below 50 %.
    """
    import numpy as np
    from fenicsgran.materials.cone import drucker_prager_yield

    K, G = material.K, material.G
    lam = K - 2 * G / 3
    alpha, _ = material.friction_and_dilatancy(np.zeros((3, 3)), np.zeros(()))
    H = material.adhesion(np.zeros(()))
    I = np.eye(3)

    def f(e):
        exx = lam * e / (lam + 2 * G)  # σ_xx = −p0 with ε_yy = −e
        eps = np.diag([exx, -e, 0.0])
        dev = eps - np.trace(eps) / 3 * I
        sig = -p0 * I + 2 * G * dev + K * np.trace(eps) * I
        return float(drucker_prager_yield(sig, strength * alpha, H))

    lo, hi = 0.0, 0.5
    if f(lo) > 0:
        return 0.0
    if f(hi) <= 0:
        return None
    for _ in range(100):
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if f(mid) <= 0 else (lo, mid)
    return lo


def _source_fingerprint() -> dict:
    """Git commit and a hash of the package sources (workers must run the same code)."""
    import hashlib
    import fenicsgran

    root = os.path.dirname(os.path.dirname(os.path.abspath(fenicsgran.__file__)))
    h = hashlib.sha1()
    for pkg in ("fenicsgran", "geometries"):
        for dirpath, dirnames, files in sorted(os.walk(os.path.join(root, pkg))):
            dirnames.sort()
            for f in sorted(files):
                if f.endswith(".py"):
                    with open(os.path.join(dirpath, f), "rb") as fh:
                        h.update(f.encode() + fh.read())
    try:
        commit = subprocess.run(
            ["git", "-C", root, "describe", "--always", "--dirty"],
            capture_output=True,
            text=True,
            timeout=30,
        ).stdout.strip()
    except (OSError, subprocess.SubprocessError):
        commit = ""
    return {"git": commit, "source_sha1": h.hexdigest()}


TIMERS = {
    "residual": "fenicsgran: residual assembly",
    "jacobian": "fenicsgran: Jacobian assembly",
    "solve": "fenicsgran: solve",
    "commit": "fenicsgran: commit",
}
"""The driver's named timer regions (:mod:`fenicsgran.timers`) the benchmark reads (key -> name)."""


def _timers():
    """(seconds, counts) of the driver's named timers on this rank, by key of :data:`TIMERS`."""
    from fenicsgran import timers

    t, n = {}, {}
    for key, name in TIMERS.items():
        n[key], t[key] = timers.total(name)
    return t, n


def _petsc_events():
    from petsc4py import PETSc

    out = {}
    for name in PETSC_EVENTS:
        info = PETSc.Log.Event(name).getPerfInfo()
        out[name] = (float(info["time"]), int(info["count"]))
    return out


def _diff_events(a, b):
    return {k: (b[k][0] - a[k][0], b[k][1] - a[k][1]) for k in a}


def worker(args) -> None:
    from mpi4py import MPI
    from petsc4py import PETSc

    PETSc.Log.begin()
    import numpy as np
    import ufl
    from dolfinx import fem
    import dolfinx.fem.petsc  # noqa: F401

    from fenicsgran import compat
    from fenicsgran.config import load_config
    from fenicsgran import kinematics
    from fenicsgran.registry import build_problem
    from fenicsgran.simulation import Simulation
    from fenicsgran.solver import PREFIX, rigid_body_modes

    comm = MPI.COMM_WORLD
    rank = comm.rank

    def say(*a):
        if rank == 0:
            print(f"[{comm.size} rank{'s' if comm.size > 1 else ''}]", *a, flush=True)

    def tmax(x):
        return comm.allreduce(x, op=MPI.MAX)

    cpu = {"solve": 0.0}

    def timed_region(fn, cpu_key=None):
        comm.Barrier()
        t0, c0 = time.perf_counter(), time.process_time()
        out = fn()
        if cpu_key:
            cpu[cpu_key] += time.process_time() - c0
        comm.Barrier()
        return out, tmax(time.perf_counter() - t0)

    overrides = (
        BASE_OVERRIDES
        + [f"mesh.size={args.size}", f"solver.linear_solver={args.linear_solver}"]
        + list(args.overrides)
    )
    cfg = load_config("biaxial", overrides=overrides)

    # ---------------------------------------------------------------- setup
    t_all = time.perf_counter()
    problem, t_mesh = timed_region(lambda: build_problem(cfg, comm))
    sim, t_sim = timed_region(lambda: Simulation(cfg, problem, comm))
    # the options the SNES's KSP/PC were configured from (the solver may remove them from
    # the global database after its first solve): replayed for the elastic reference
    snes_opts = {
        k[len(PREFIX) :]: v
        for k, v in PETSc.Options().getAll().items()
        if k.startswith(PREFIX) and not k[len(PREFIX) :].startswith("snes_")
    }
    _, t_start = timed_region(lambda: problem.start(sim))
    cells = comm.allreduce(problem.mesh.topology.index_map(problem.mesh.topology.dim).size_local)
    say(
        f"{cells} cells, {sim.n_dofs} dofs, {sim.linear_solver}; mesh {t_mesh:.2f} s, "
        f"forms+JIT {t_sim:.2f} s, observables {t_start:.2f} s"
    )

    solver = sim.solver
    ld = cfg.loading
    t_end, _ = problem.time_span()
    ctrl = sim.step_controller()
    dt_max = ctrl.dt_max
    rate = ld.axial_strain_rate

    def plastic_now():
        r = sim.qp.owned("plastic_strain_rate")
        return comm.allreduce(float(np.max(r)) if r.size else 0.0, op=MPI.MAX) > 0.0

    def attempt(dt):
        """One load step through Simulation.step, as Simulation.run takes it; the solve and the
        commit from the driver's named timers (max over ranks)."""
        rec = {"t": sim.t + dt, "dt": dt, "axial_strain": rate * (sim.t + dt)}
        before, _ = _timers()
        outcome, _ = timed_region(lambda: sim.step(dt), "solve" if measuring else None)
        after, _ = _timers()
        rec["t_solve"] = tmax(after["solve"] - before["solve"])
        rec["t_commit"] = tmax(after["commit"] - before["commit"])
        result = outcome.solve
        rec["ksp_iterations"] = solver.snes.getLinearSolveIterations()  # of this SNES solve
        rec.update(iterations=result.iterations, converged=outcome.accepted, reason=result.reason)
        if not rec["converged"]:
            return rec
        row, rec["t_observe"] = timed_region(lambda: problem.observe(sim))
        rec["axial_stress"] = row["axial_stress"]
        rec["plastic"] = plastic_now()
        return rec

    # ---------------------------------------------------------------- warm-up
    measuring = False
    dt_first = ctrl.next_dt(0.0, t_end)
    w1 = attempt(dt_first)
    e_weak = _homogeneous_yield_strain(
        sim.material,
        ld.confining_pressure,
        min(cfg.mesh.weak_zone_strength, 1.0) if cfg.mesh.weak_zone_size > 0 else 1.0,
    )
    e_bulk = _homogeneous_yield_strain(sim.material, ld.confining_pressure, 1.0)
    if args.start_strain is not None:
        e_start = args.start_strain
    elif e_weak is None:
        e_start = rate * sim.t
    else:
        e_start = max(e_weak - 0.5 * rate * dt_max, rate * sim.t)
    w2 = None
    if e_start / rate > sim.t * (1 + 1e-12):
        w2 = attempt(e_start / rate - sim.t)
    warm = [w for w in (w1, w2) if w]
    for w in warm:
        if not w["converged"]:
            raise RuntimeError(f"warm-up step did not converge: {w}")
    say(
        f"warm-up: {len(warm)} step(s) to axial strain {rate * sim.t:.4%} "
        f"(weak-zone yield {e_weak if e_weak is None else f'{e_weak:.4%}'}, "
        f"bulk yield {e_bulk if e_bulk is None else f'{e_bulk:.4%}'}), "
        + ", ".join(f"{w['iterations']} its {w['t_solve']:.2f} s" for w in warm)
    )

    # ---------------------------------------------------------------- measured steps
    measuring = True
    ev0 = _petsc_events()
    tm0 = _timers()
    steps = []
    t_loop = time.perf_counter()
    while len([s for s in steps if s["converged"]]) < args.steps and sim.t < t_end * (1 - 1e-12):
        dt = ctrl.next_dt(sim.t, t_end)
        rec = attempt(dt)
        steps.append(rec)
        if rec["converged"]:
            ctrl.accepted(rec["iterations"])
            say(
                f"step {sim.step_count:3d}  eps_a {rec['axial_strain']:.4%}  "
                f"sigma_a {rec['axial_stress'] / 1e3:7.2f} kPa  its {rec['iterations']:2d}  "
                f"solve {rec['t_solve']:6.2f} s  commit {rec['t_commit']:.3f} s"
                f"  observe {rec['t_observe']:.3f} s  {'plastic' if rec['plastic'] else 'elastic'}"
            )
        else:
            say(
                f"step {sim.step_count + 1:3d}  eps_a {rec['axial_strain']:.4%}  NOT converged "
                f"(reason {rec['reason']}, {rec['iterations']} its, {rec['t_solve']:.2f} s); "
                "cutting"
            )
            if not ctrl.rejected():
                raise RuntimeError("step below the minimum")
    t_loop = tmax(time.perf_counter() - t_loop)
    ev = _diff_events(ev0, _petsc_events())
    tm1 = _timers()
    py_time = {k: tm1[0].get(k, 0.0) - tm0[0].get(k, 0.0) for k in ("residual", "jacobian")}
    py_count = {k: tm1[1].get(k, 0) - tm0[1].get(k, 0) for k in ("residual", "jacobian")}

    # Newton iteration time over the plastic steps (failed attempts count: they are real work)
    meas = [s for s in steps if (not s["converged"]) or s["plastic"]]
    its = sum(s["iterations"] for s in meas)
    t_snes = sum(s["t_solve"] for s in meas)
    all_its = sum(s["iterations"] for s in steps)
    all_snes = sum(s["t_solve"] for s in steps)
    ok = [s for s in steps if s["converged"]]
    n_ok = max(len(ok), 1)
    t_newton = t_snes / its if its else float("nan")

    # breakdown over all measured steps (max over ranks of each rank's accumulated time)
    def per_it(x):
        return tmax(x) / all_its if all_its else float("nan")

    breakdown = {
        "residual_assembly": per_it(py_time["residual"]),
        "jacobian_assembly": per_it(py_time["jacobian"]),
        "snes_total": all_snes / all_its if all_its else float("nan"),
        # PETSc events (per rank, max over ranks); with GAMG the smoothers' eigenvalue
        # estimates are logged both under PCSetUp and KSPSolve, so they may overlap
        "pc_setup": per_it(ev["PCSetUp"][0]),
        "ksp_solve": per_it(ev["KSPSolve"][0]),
    }
    breakdown["linear_solve_and_rest"] = (
        breakdown["snes_total"] - breakdown["residual_assembly"] - breakdown["jacobian_assembly"]
    )
    counts = {
        "residual_evaluations": py_count["residual"],
        "jacobian_evaluations": py_count["jacobian"],
        "linear_solves": ev["KSPSolve"][1],
        "pc_setups": ev["PCSetUp"][1],
        "newton_iterations": all_its,
    }
    per_step = {
        "commit": sum(s["t_commit"] for s in ok) / n_ok,
        "observe": sum(s["t_observe"] for s in ok) / n_ok,
        "solve": sum(s["t_solve"] for s in ok) / n_ok,
    }

    # ---------------------------------------------------------------- linear elastic reference
    V = sim.V
    v, du = ufl.TestFunction(V), ufl.TrialFunction(V)
    if hasattr(kinematics, "GRADIENTS"):
        grad = kinematics.GRADIENTS[problem.formulation]

        def strain(w):
            return ufl.sym(grad(w))
    else:
        strain = kinematics.STRAINS[problem.formulation]
    mat = sim.material
    if hasattr(mat, "K") and hasattr(mat, "G"):
        K, G = mat.K, mat.G
    else:
        E, nu = cfg.material.E, cfg.material.nu
        K, G = E / (3 * (1 - 2 * nu)), E / (2 * (1 + nu))
    I3 = ufl.Identity(3)

    def sigma_el(e):
        return 2 * G * (e - ufl.tr(e) / 3 * I3) + K * ufl.tr(e) * I3

    (a_form, L_form), t_jit_el = timed_region(
        lambda: (
            fem.form(ufl.inner(sigma_el(strain(du)), strain(v)) * sim.dx),
            fem.form(
                problem.external_work(v) - ufl.inner(problem.initial_stress(), strain(v)) * sim.dx
            ),
        )
    )
    bcs = sim.bcs  # the same Dirichlet conditions (current platen displacement)
    A = fem.petsc.create_matrix(a_form)
    b = fem.petsc.create_vector(L_form)
    uel = fem.Function(V)
    x = compat.petsc_vec(uel)
    if sim.linear_solver == "gamg":
        A.setNearNullSpace(rigid_body_modes(V))
    ksp = PETSc.KSP().create(comm)
    el_prefix = "biaxial_bench_elastic_"
    opts = PETSc.Options()
    for k, val in snes_opts.items():  # the options the SNES's KSP was built from
        opts[el_prefix + k] = val
    ksp.setOptionsPrefix(el_prefix)
    ksp.setOperators(A)
    ksp.setFromOptions()
    for k in snes_opts:
        opts.delValue(el_prefix + k)

    def describe(k):
        pc = k.getPC()
        d = {"ksp_type": k.getType(), "pc_type": pc.getType(), "max_it": k.getTolerances()[3]}
        if pc.getType() in ("lu", "cholesky"):
            d["factor_solver_type"] = pc.getFactorSolverType()
        return d

    newton_ksp, elastic_ksp = describe(solver.snes.getKSP()), describe(ksp)
    newton_ksp["rtol"] = elastic_ksp["rtol"] = ksp.getTolerances()[
        0
    ]  # (Eisenstat-Walker varies the Newton one)
    if newton_ksp != elastic_ksp:
        raise RuntimeError(
            f"elastic reference KSP {elastic_ksp} differs from the Newton KSP {newton_ksp}"
        )
    say(f"linear solver (Newton and elastic): {newton_ksp}")

    def assemble_matrix():
        A.zeroEntries()
        fem.petsc.assemble_matrix(A, a_form, bcs=bcs)
        A.assemble()

    def assemble_vector():
        with b.localForm() as bl:
            bl.set(0.0)
        fem.petsc.assemble_vector(b, L_form)
        compat.apply_lifting(b, [a_form], [bcs], x0=[], alpha=1.0)
        b.ghostUpdate(addv=PETSc.InsertMode.ADD, mode=PETSc.ScatterMode.REVERSE)
        compat.set_bc(b, bcs)

    def solve():
        ksp.setOperators(A)  # as SNES does every iteration: fresh factorization / setup
        ksp.solve(b, x)

    el = []
    for r in range(args.repeats):
        comm.Barrier()
        t0, c0 = time.perf_counter(), time.process_time()
        assemble_matrix()
        t1 = time.perf_counter()
        assemble_vector()
        t2 = time.perf_counter()
        solve()
        t3, c3 = time.perf_counter(), time.process_time()
        comm.Barrier()
        t4 = time.perf_counter()
        rec = {
            "total": tmax(t4 - t0),
            "matrix": tmax(t1 - t0),
            "vector": tmax(t2 - t1),
            "solve": tmax(t3 - t2),
            "cpu": tmax(c3 - c0),
            "reason": int(ksp.getConvergedReason()),
            "ksp_its": int(ksp.getIterationNumber()),
        }
        el.append(rec)
        say(
            f"elastic assemble+solve #{r + 1}: {rec['total']:.3f} s (matrix {rec['matrix']:.3f}, "
            f"vector {rec['vector']:.3f}, solve {rec['solve']:.3f}, KSP reason {rec['reason']}, "
            f"{rec['ksp_its']} its)"
        )
        if rec["reason"] <= 0:
            raise RuntimeError(f"elastic reference solve failed: KSP reason {rec['reason']}")
    best = min(el, key=lambda r: r["total"])
    # sanity: the elastic solve is a real solution (residual of the assembled system)
    rvec = b.duplicate()
    A.mult(x, rvec)
    rvec.axpy(-1.0, b)
    rel_res = rvec.norm() / max(b.norm(), 1e-300)
    t_elastic = best["total"]
    cpu_elastic = min(r["cpu"] for r in el)

    result = {
        "nprocs": comm.size,
        "dofs": sim.n_dofs,
        "cells": cells,
        "mesh_size": args.size,
        "linear_solver": sim.linear_solver,
        "overrides": overrides,
        "setup": {
            "mesh": t_mesh,
            "simulation_forms_jit": t_sim,
            "observables": t_start,
            "elastic_forms_jit": t_jit_el,
        },
        "yield_strain": {
            "weak_zone": e_weak,
            "bulk": e_bulk,
            "warmup_end": rate * (w1["t"] if not w2 else w2["t"]),
        },
        "warmup": warm,
        "steps": steps,
        "newton_iterations_per_step": [s["iterations"] for s in steps if s["converged"]],
        "plastic_steps": len([s for s in meas if s["converged"]]),
        "failed_attempts": len([s for s in steps if not s["converged"]]),
        "newton_iterations_measured": its,
        "t_newton_iteration": t_newton,
        "t_newton_iteration_all_steps": all_snes / all_its if all_its else float("nan"),
        "cpu_newton_iteration_all_steps": tmax(cpu["solve"]) / all_its if all_its else float("nan"),
        "breakdown_per_iteration": breakdown,
        "counts": counts,
        "ksp": newton_ksp,
        "ksp_iterations_per_newton_iteration": (
            sum(st["ksp_iterations"] for st in steps) / all_its if all_its else float("nan")
        ),
        "per_step": per_step,
        "petsc_events": {k: {"time_max": tmax(t), "count": c} for k, (t, c) in ev.items()},
        "elastic": {"repeats": el, "best": best, "relative_residual": rel_res},
        "t_elastic": t_elastic,
        "cpu_elastic": cpu_elastic,
        "ratio": t_newton / t_elastic,
        "loop_time": t_loop,
        "wall_time": tmax(time.perf_counter() - t_all),
    }
    say(
        f"t_newton_iteration {t_newton:.4f} s over {its} its; t_elastic {t_elastic:.4f} s; "
        f"ratio {result['ratio']:.3f}"
    )
    if rank == 0 and args.result:
        write_json(args.result, result)


def write_json(path, obj) -> None:
    """Write ``obj`` as strict JSON: NaN and ±inf (a path without plastic steps, a run without
    Newton iterations) become null instead of the bare ``NaN`` a strict parser refuses."""
    import math

    def finite(v):
        if isinstance(v, float) and not math.isfinite(v):
            return None
        if isinstance(v, dict):
            return {k: finite(x) for k, x in v.items()}
        if isinstance(v, (list, tuple)):
            return [finite(x) for x in v]
        return v

    os.makedirs(os.path.dirname(os.path.abspath(path)), exist_ok=True)
    with open(path, "w") as fh:
        json.dump(finite(obj), fh, indent=1, allow_nan=False)


# =========================================================================== driver
def _mpirun_prefix() -> list:
    env = (os.environ.get("FENICSGRAN_MPIRUN") or os.environ.get("MPIRUN") or "").strip()
    if env:
        cmd = shlex.split(env)
    else:
        exe = shutil.which("mpirun") or shutil.which("mpiexec")
        if exe is None:
            raise SystemExit("biaxial_bench: mpirun/mpiexec not found (set FENICSGRAN_MPIRUN)")
        cmd = [exe]
        try:
            text = subprocess.run([exe, "--version"], capture_output=True, text=True, timeout=30)
            openmpi = (
                "Open MPI" in text.stdout + text.stderr or "OpenRTE" in text.stdout + text.stderr
            )
        except (OSError, subprocess.SubprocessError):
            openmpi = False
        if openmpi:
            if hasattr(os, "geteuid") and os.geteuid() == 0:
                cmd.append("--allow-run-as-root")
            cmd.append("--oversubscribe")
    if cmd[-1] in ("-n", "-np"):
        cmd = cmd[:-1]
    return cmd


def _cpu_ticks():
    """(busy, total) CPU ticks of the whole machine since boot (Linux /proc/stat), or None."""
    try:
        with open("/proc/stat") as fh:
            vals = [int(v) for v in fh.readline().split()[1:9]]
    except (OSError, ValueError):
        return None
    return sum(vals) - vals[3] - vals[4], sum(vals)


def _busy_cores(interval: float = 2.0):
    """Cores kept busy by all processes over the next ``interval`` seconds (None if unknown)."""
    a = _cpu_ticks()
    time.sleep(interval)
    b = _cpu_ticks()
    if a is None or b is None:
        return None
    return (b[0] - a[0]) / os.sysconf("SC_CLK_TCK") / interval


def _idle_check_on_ranks(comm, limit: float):
    """The idle check of an MPI run: rank 0 waits up to ``limit`` s for idle cores and measures
    the cores other processes use; the other ranks sleep meanwhile (a rank waiting in a
    blocking MPI call polls, and would count as a busy core).  Returns the busy cores on
    every rank (None if unknown)."""
    busy = None
    if comm.rank == 0:
        if limit > 0:
            _wait_idle(limit)
        busy = _busy_cores()
    request = comm.Ibarrier()
    while not request.Test():
        time.sleep(0.05)
    return comm.bcast(busy)


def _wait_idle(limit: float) -> None:
    """Wait up to ``limit`` s until other processes use less than 0.25 of a core."""
    t0 = time.perf_counter()
    busy = _busy_cores()
    while busy is not None and busy > 0.25:
        if time.perf_counter() - t0 > limit:
            print(
                f"note: the machine is busy ({busy:.2f} cores used by other processes); "
                f"running anyway after waiting {limit:.0f} s",
                flush=True,
            )
            return
        time.sleep(5.0)
        busy = _busy_cores()


def _run_worker(args, nprocs: int, result_file: str) -> dict:
    cmd = _mpirun_prefix() + [
        "-n",
        str(nprocs),
        sys.executable,
        "-m",
        "mpi4py",
        os.path.abspath(__file__),
        "--worker",
        "--result",
        result_file,
        "--size",
        repr(args.size),
        "--steps",
        str(args.steps),
        "--linear-solver",
        args.linear_solver,
        "--repeats",
        str(args.repeats),
    ]
    if args.start_strain is not None:
        cmd += ["--start-strain", repr(args.start_strain)]
    for o in args.overrides:
        cmd += ["--set", o]
    env = dict(os.environ)
    env["OMP_NUM_THREADS"] = "1"
    env.setdefault("OMPI_MCA_btl_vader_single_copy_mechanism", "none")
    import resource

    print("$ " + " ".join(shlex.quote(c) for c in cmd), flush=True)
    ticks0, ru0, t0 = (
        _cpu_ticks(),
        resource.getrusage(resource.RUSAGE_CHILDREN),
        time.perf_counter(),
    )
    proc = subprocess.Popen(cmd, env=env, start_new_session=True)
    try:
        rc = proc.wait(timeout=args.timeout)
    except subprocess.TimeoutExpired:
        os.killpg(proc.pid, 9)
        proc.wait()
        raise SystemExit(
            f"biaxial_bench: worker with {nprocs} ranks timed out after {args.timeout:.0f} s"
        )
    wall = time.perf_counter() - t0
    ticks1, ru1 = _cpu_ticks(), resource.getrusage(resource.RUSAGE_CHILDREN)
    if rc != 0:
        raise SystemExit(f"biaxial_bench: worker with {nprocs} ranks failed (exit code {rc})")
    with open(result_file) as fh:
        out = json.load(fh)
    # CPU used by other processes while the worker ran: machine busy time minus our own
    ours = (ru1.ru_utime + ru1.ru_stime) - (ru0.ru_utime + ru0.ru_stime)
    if ticks0 and ticks1:
        busy = (ticks1[0] - ticks0[0]) / os.sysconf("SC_CLK_TCK")
        out["foreign_cores"] = max(busy - ours, 0.0) / wall
    else:
        out["foreign_cores"] = None
    if out["foreign_cores"] is not None and out["foreign_cores"] > 0.1:
        print(
            f"WARNING: other processes kept {out['foreign_cores']:.2f} cores busy on average "
            "during the "
            f"{nprocs}-rank run (of {os.cpu_count()}); its timings are inflated",
            flush=True,
        )
    return out


def _table(runs: list, speedups: dict) -> str:
    lines = []
    hdr = (
        f"{'dofs':>8} {'ranks':>5} {'solver':>6} {'plastic':>7} {'its/step':>8} "
        f"{'t_newton_it':>11} {'t_elastic':>9} {'ratio':>6} {'speedup_N':>9} {'speedup_E':>9}"
    )
    lines += [hdr, "-" * len(hdr)]
    for r in runs:
        its = r["newton_iterations_per_step"]
        mean = r["newton_iterations_measured"] / max(r["plastic_steps"] + r["failed_attempts"], 1)
        s = speedups.get(r["nprocs"], {})
        sn = f"{s['newton']:.2f}" if s else "-"
        se = f"{s['elastic']:.2f}" if s else "-"
        lines.append(
            f"{r['dofs']:>8} {r['nprocs']:>5} {r['linear_solver']:>6} {r['plastic_steps']:>7} "
            f"{mean:>8.2f} {r['t_newton_iteration']:>10.4f}s {r['t_elastic']:>8.4f}s "
            f"{r['ratio']:>6.3f} {sn:>9} {se:>9}"
        )
        fc = r.get("foreign_cores")
        lines.append(
            f"{'':>8} iterations per step: {its}"
            + (f"  ({r['failed_attempts']} failed attempt(s))" if r["failed_attempts"] else "")
            + (f"  [other processes: {fc:.2f} cores]" if fc is not None else "")
        )
    return "\n".join(lines)


def _breakdown(r: dict) -> str:
    b = r["breakdown_per_iteration"]
    tot = b["snes_total"]
    out = [
        f"  {r['nprocs']} rank(s): Newton iteration breakdown over all measured steps "
        f"({r['counts']['newton_iterations']} its; {r['counts']['residual_evaluations']} residual "
        f"and {r['counts']['jacobian_evaluations']} Jacobian evaluations, "
        f"{r['counts']['linear_solves']} linear solves):"
    ]
    rows = [
        ("residual assembly", "residual_assembly"),
        ("Jacobian assembly", "jacobian_assembly"),
        ("linear solve + SNES rest (by difference)", "linear_solve_and_rest"),
        ("  of which PCSetUp (factorization/AMG setup)", "pc_setup"),
        ("  of which KSPSolve (solves/Krylov)", "ksp_solve"),
    ]
    for label, k in rows:
        out.append(f"    {label:<46s} {b[k]:8.4f} s  {100 * b[k] / tot:5.1f} %")
    out.append(
        f"    {'= solve() per Newton iteration':<46s} {tot:8.4f} s   "
        "(assembly, events: max over ranks)"
    )
    ps = r["per_step"]
    e = r["elastic"]["best"]
    if r["ksp"]["ksp_type"] != "preonly":
        out.append(
            f"    Krylov iterations: {r['ksp_iterations_per_newton_iteration']:.1f} per Newton "
            "iteration, "
            f"{e['ksp_its']} in the elastic solve"
        )
    out.append(
        f"    CPU time (max over ranks): {r['cpu_newton_iteration_all_steps']:.4f} s per Newton "
        "iteration, "
        f"{r['cpu_elastic']:.4f} s per elastic solve"
    )
    out.append(
        f"    per converged step: solve {ps['solve']:.3f} s, commit (quadrature-point state) "
        f"{ps['commit']:.3f} s, observables {ps['observe']:.3f} s"
    )
    out.append(
        f"    elastic reference: matrix {e['matrix']:.4f} s, vector {e['vector']:.4f} s, "
        f"solve {e['solve']:.4f} s (relative residual {r['elastic']['relative_residual']:.1e})"
    )
    s = r["setup"]
    out.append(
        f"    setup: mesh {s['mesh']:.2f} s, "
        f"Simulation (forms, JIT) {s['simulation_forms_jit']:.2f} s, "
        f"observables {s['observables']:.2f} s; worker wall time {r['wall_time']:.1f} s"
    )
    return "\n".join(out)


def main(argv=None) -> int:
    args = _parser().parse_args(argv)
    if args.worker:
        worker(args)
        return 0
    nprocs = [int(p) for p in args.nprocs_list.split(",") if p.strip()]
    from fenicsgran import environment

    linear_algebra = environment.linear_algebra_info()
    print(f"linear algebra: BLAS {linear_algebra['blas']} ({linear_algebra['blas_library']}), "
          f"PETSc {linear_algebra['petsc']}, MUMPS {linear_algebra['mumps']}", flush=True)
    blas_warning = environment.blas_warning(linear_algebra)
    if blas_warning:
        print(f"WARNING: {blas_warning}; the timings below are not representative", flush=True)
    runs = []
    t0 = time.perf_counter()
    with tempfile.TemporaryDirectory(prefix="biaxial_bench_") as tmp:
        for n in nprocs:
            before = _source_fingerprint()
            if args.wait_idle > 0:
                _wait_idle(args.wait_idle)
            load = os.getloadavg()[0]
            run = _run_worker(args, n, os.path.join(tmp, f"result_{n}.json"))
            run["source"] = before
            run["load_average_before"] = load
            run["source_changed_during_run"] = _source_fingerprint() != before
            runs.append(run)
    sources = {r["source"]["source_sha1"] for r in runs}
    if len(sources) > 1 or any(r["source_changed_during_run"] for r in runs):
        print(
            "WARNING: the package sources changed between the workers "
            + ", ".join(
                f"{r['nprocs']} rank(s): {r['source']['git']} {r['source']['source_sha1'][:10]}"
                for r in runs
            )
            + " -- the comparison is not like for like",
            flush=True,
        )
    base = next((r for r in runs if r["nprocs"] == 1), None)
    speedups = {}
    if base:
        for r in runs:
            if r["nprocs"] != 1:
                speedups[r["nprocs"]] = {
                    "newton": base["t_newton_iteration"] / r["t_newton_iteration"],
                    "elastic": base["t_elastic"] / r["t_elastic"],
                    # CPU time (max over ranks): less sensitive to other processes on the cores
                    "newton_cpu": base["cpu_newton_iteration_all_steps"]
                    / r["cpu_newton_iteration_all_steps"],
                    "elastic_cpu": base["cpu_elastic"] / r["cpu_elastic"],
                }
    print()
    print(
        f"biaxial benchmark: mesh.size={args.size}, linear solver {args.linear_solver}, "
        f"{args.steps} measured steps (total {time.perf_counter() - t0:.0f} s)"
    )
    print(_table(runs, speedups))
    print()
    for r in runs:
        print(_breakdown(r))
    # targets
    print()
    failed = []
    big = [r for r in runs if r["dofs"] >= TARGET_MIN_DOFS]
    for r in runs:
        ok = r["ratio"] <= TARGET_RATIO
        print(
            f"target ratio <= {TARGET_RATIO} ({r['nprocs']} rank(s), {r['dofs']} dofs): "
            f"{r['ratio']:.3f}  {'PASS' if ok else 'FAIL'}"
        )
        if not ok and r["dofs"] >= TARGET_MIN_DOFS:
            failed.append("ratio")
    for n, s in speedups.items():
        r = next(x for x in runs if x["nprocs"] == n)
        ok = s["newton"] >= TARGET_SPEEDUP
        tag = (
            ""
            if r["dofs"] >= TARGET_MIN_DOFS
            else f" (only {r['dofs']} dofs: target applies at >= {TARGET_MIN_DOFS})"
        )
        print(
            f"target Newton speed-up 1 -> {n} ranks >= {TARGET_SPEEDUP}: {s['newton']:.2f}  "
            f"{'PASS' if ok else 'FAIL'}{tag}   (elastic solve: {s['elastic']:.2f}; "
            f"from CPU times: Newton {s['newton_cpu']:.2f}, elastic {s['elastic_cpu']:.2f})"
        )
        if not ok and r["dofs"] >= TARGET_MIN_DOFS:
            failed.append("speedup")
    if not big:
        print(
            f"note: fewer than {TARGET_MIN_DOFS} dofs; "
            f"the targets are defined at >= {TARGET_MIN_DOFS}"
        )
    if args.json:
        write_json(
            args.json,
            {
                "args": {k: v for k, v in vars(args).items() if k not in ("worker", "result")},
                "linear_algebra": linear_algebra,
                "runs": runs,
                "speedup": {str(k): v for k, v in speedups.items()},
                "targets": {
                    "ratio_max": TARGET_RATIO,
                    "speedup_min": TARGET_SPEEDUP,
                    "min_dofs": TARGET_MIN_DOFS,
                    "missed": sorted(set(failed)),
                },
            },
        )
        print(f"wrote {args.json}")
    return 1 if (args.check and failed) else 0


if __name__ == "__main__":
    sys.exit(main())
