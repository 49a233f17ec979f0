#!/usr/bin/env python3
"""The solver-scaling tables of bench/README.md: run the series and print them.

Runs ``bench/linear_solver_bench.py`` for every (problem, mesh size, ranks, linear solver) of a
series, one run at a time (each first waits for idle cores), keeps each run's JSON in
``--outdir`` and prints, per problem, a Markdown table — dofs, ranks, solver, whether the path
was completed, Newton iterations per plastic step, Krylov iterations per Newton iteration,
seconds per Newton iteration, µs per dof and Newton iteration, the ratio to one CG + GAMG
elastic assemble-and-solve on the same mesh, the 1 → 2 rank speed-up, the peak axial stress
(kPa) and the idle check (cores other processes used when the run started) — followed by the
figures the issue "Scale" sets targets for (cost per dof flat within ±30 % over the sizes,
Newton ≤ 1.0 elastic solve at the largest size, 2-rank speed-up ≥ 1.8 at ≥ 200k dofs,
≤ 5 Newton iterations per plastic step).

Series (the load paths of bench/README.md):

* ``2d``: the biaxial test, from just below the weak-zone yield to ε = 0.47 % (hardening),
  sizes 0.02, 0.01, 0.0043 m (47k, 187k, 1.01M dofs);
* ``3d``: the 3D cylinder, ε = 0.33 → 0.38 % (hardening), sizes 0.13, 0.09, 0.065, 0.046,
  0.043 m (22k, 54k, 141k, 339k, 403k dofs; the direct solvers to 141k);
* ``quick``: one small size of each (a check of the tool, minutes).

Usage::

    bench/solver_tables.py [--series 2d,3d] [--ranks 1,2] [--solvers mumps,elastic_amg]
                           [--repeats 1] [--outdir results/bench] [--reuse] [--only-print]

``--reuse`` skips runs whose JSON is already in ``--outdir``; ``--only-print`` prints the
tables of the JSON files found there without running anything.  ``--repeats N`` runs each
(size, solver) N times with the rank counts in turn (1, 2, 1, 2, ...): each 2-rank run's
speed-up is taken against the 1-rank run just before it, and the target line gives the median
over the pairs and their range.  On a shared machine a 2-rank run can be slowed by another
guest by 20 % or more while a 1-rank run is not (bench/README.md), so one pair is not enough to
decide the speed-up target.  The cost-per-dof and ratio lines use, per size, the run with the
median time.  The mpirun command is the one of ``bench/biaxial_bench.py``
(``$FENICSGRAN_MPIRUN``).  A full ``2d,3d`` series on 2 cores
takes about two hours; the 1.01M-dof 2D runs need about 5 GB.
"""

from __future__ import annotations

import argparse
import glob
import json
import os
import re
import statistics
import subprocess
import sys

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, HERE)
from biaxial_bench import _mpirun_prefix, _wait_idle  # noqa: E402
from fenicsgran import environment  # noqa: E402

SERIES = {
    "2d": {"problem": "biaxial", "sizes": [0.02, 0.01, 0.0043], "args": ["--end", "0.0047"]},
    "3d": {"problem": "cylinder", "sizes": [0.13, 0.09, 0.065, 0.046, 0.043],
           "args": ["--start", "0.0033", "--end", "0.0038", "--set", "solver.linesearch=bt"],
           # MUMPS's 3D factorization grows too fast beyond 141k dofs (18 s per Newton iteration
           # on 2 ranks there): the direct solvers stop at this size
           "direct_min_size": 0.065},
}
QUICK = [("2d", 0.04), ("3d", 0.2)]   # series "quick": one small size of each
TARGETS = {"flat": 0.30, "ratio": 1.0, "speedup": 1.8, "speedup_dofs": 200_000, "newton": 5.0}


def run_file(outdir, problem, size, ranks, solver, repeat=0):
    """The JSON path of one run (repeat 0 has no suffix, repeat k > 0 ends in ``_r{k}``)."""
    suffix = f"_r{repeat}" if repeat else ""
    return os.path.join(outdir, f"{problem}_h{size:g}_np{ranks}_{solver}{suffix}.json")


def repeat_of(path):
    """The repeat index encoded in a run file's name (0 without a ``_r{k}`` suffix)."""
    match = re.search(r"_r(\d+)\.json$", os.path.basename(path))
    return int(match.group(1)) if match else 0


def run_one(series, size, ranks, solver, outdir, reuse, wait_idle, repeat=0) -> bool:
    """One ``linear_solver_bench.py`` run under mpirun, its JSON written to ``outdir``; False
    when it failed (a non-zero exit or no result), its file then removed, so that no table
    shows an earlier run's numbers for it."""
    spec = SERIES[series]
    path = run_file(outdir, spec["problem"], size, ranks, solver, repeat)
    if reuse and os.path.exists(path):
        return True
    cmd = _mpirun_prefix() + ["-n", str(ranks), sys.executable, "-m", "mpi4py",
                              os.path.join(HERE, "linear_solver_bench.py"),
                              "--problem", spec["problem"], "--size", str(size),
                              "--set", f"solver.linear_solver={solver}", "--json", path,
                              "--wait-idle", "0", *spec["args"]]
    print(f"# {spec['problem']} h = {size:g} m, {ranks} rank(s), {solver}"
          + (f", repeat {repeat}" if repeat else ""), flush=True)
    # wait here, not in the workers: under mpirun the other ranks spin while rank 0 waits,
    # so that the machine never looks idle to it
    _wait_idle(wait_idle)
    proc = subprocess.run(cmd, stdin=subprocess.DEVNULL, stdout=subprocess.PIPE,
                          stderr=subprocess.STDOUT, text=True)
    lines = proc.stdout.strip().splitlines()
    results = [ln for ln in lines if ln.startswith("RESULT")]
    if results and proc.returncode == 0 and os.path.exists(path):
        print("  " + results[-1], flush=True)
        return True
    print(f"  failed (exit {proc.returncode}): {lines[-1] if lines else 'no output'}",
          flush=True)
    if os.path.exists(path):
        os.remove(path)   # (an earlier run's file, or this one's of a run that then failed)
    return False


def load(outdir):
    """Every run JSON in ``outdir``, grouped by problem."""
    runs = {}
    for path in sorted(glob.glob(os.path.join(outdir, "*.json"))):
        with open(path) as fh:
            r = json.load(fh)
        if "t_per_newton" in r:
            r["repeat"] = repeat_of(path)
            runs.setdefault(r["problem"], []).append(r)
    return runs


def table(runs):
    """The Markdown table of one problem's runs and the lines against the targets."""
    runs = sorted(runs, key=lambda r: (r["dofs"], r["linear_solver"], r.get("repeat", 0),
                                       r["ranks"]))
    serial = {(r["dofs"], r["linear_solver"], r.get("repeat", 0)): r["t_per_newton"]
              for r in runs if r["ranks"] == 1}

    def speedup(r):
        """t(1 rank)/t(this run) per Newton iteration against the 1-rank run of the same repeat
        (the runs of a repeat follow each other), None without one or on 1 rank."""
        t1 = serial.get((r["dofs"], r["linear_solver"], r.get("repeat", 0)))
        return t1 / r["t_per_newton"] if t1 and r["ranks"] > 1 else None

    out = ["| dofs | ranks | solver | repeat | done | Newton/plastic step (max) | Krylov/Newton | "
           "s/Newton | µs/(dof·Newton) | CG+GAMG elastic s | ratio | speed-up | peak kPa | busy |",
           "|---|---|---|---|---|---|---|---|---|---|---|---|---|---|"]
    for r in runs:
        su = speedup(r)
        busy = r.get("busy_cores_before")
        out.append(
            f"| {r['dofs']:,} | {r['ranks']} | {r['linear_solver']} | {r.get('repeat', 0)} | "
            f"{'yes' if r['converged'] else '**no**'} | "
            f"{r['newton_per_plastic_step']:.2f} ({r['max_newton']}) | "
            f"{r['krylov_per_newton']:.1f} | {r['t_per_newton']:.3f} | "
            f"{1e6 * r['t_per_newton'] / r['dofs']:.1f} | {r['t_elastic']:.3f} | "
            f"{r['ratio']:.2f} | {'' if su is None else f'{su:.2f}'} | "
            f"{r['peak_axial_stress'] / 1e3:.3f} | "
            f"{'' if busy is None else f'{busy:.2f}'} |")
    out.append("")
    repeats = {}   # (solver, ranks, dofs) -> the runs of its repeats
    for r in runs:
        repeats.setdefault((r["linear_solver"], r["ranks"], r["dofs"]), []).append(r)
    for (solver, ranks) in sorted({key[:2] for key in repeats}):
        # one representative per size: the median s/Newton over the repeats
        group = [median_run(repeats[key]) for key in sorted(repeats) if key[:2] == (solver, ranks)]
        cost = [r["t_per_newton"] / r["dofs"] for r in group]
        mean = sum(cost) / len(cost)
        spread = max(abs(c / mean - 1) for c in cost)
        largest = max(group, key=lambda r: r["dofs"])
        newton = max(r["newton_per_plastic_step"] for r in group)
        flat = (f"cost per dof within ±{100 * spread:.0f} % of the mean (target "
                f"±{100 * TARGETS['flat']:.0f} %)" if len(group) > 1 else "one size")
        out.append(
            f"- {solver}, {ranks} rank(s), {len(group)} size(s): {flat}; "
            f"ratio at {largest['dofs']:,} dofs {largest['ratio']:.2f} (target ≤ "
            f"{TARGETS['ratio']:.1f}); Newton per plastic step ≤ {newton:.2f} (target ≤ "
            f"{TARGETS['newton']:.0f})")
    pairs = {}
    for r in runs:
        su = speedup(r)
        if su is not None and r["ranks"] == 2 and r["dofs"] >= TARGETS["speedup_dofs"]:
            pairs.setdefault((r["dofs"], r["linear_solver"]), []).append(su)
    for (dofs, solver), values in sorted(pairs.items()):
        spread = (f" (median of {len(values)} pairs, {min(values):.2f}–{max(values):.2f})"
                  if len(values) > 1 else "")
        out.append(f"- 2-rank speed-up, {solver} at {dofs:,} dofs: "
                   f"{statistics.median(values):.2f}{spread} (target ≥ {TARGETS['speedup']})")
    return "\n".join(out)


def median_run(group):
    """The run of ``group`` with the median s/Newton (the lower one of an even count)."""
    group = sorted(group, key=lambda r: r["t_per_newton"])
    return group[(len(group) - 1) // 2]


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    p.add_argument("--series", default="2d,3d", help="comma list of 2d, 3d, quick")
    p.add_argument("--ranks", default="1,2")
    p.add_argument("--solvers", default="mumps,elastic_amg")
    p.add_argument("--outdir", default="results/bench")
    p.add_argument("--reuse", action="store_true", help="skip runs whose JSON exists")
    p.add_argument("--only-print", action="store_true", help="print the tables, run nothing")
    p.add_argument("--repeats", type=int, default=1,
                   help="run each (size, solver) this many times, the rank counts in turn; "
                        "the speed-up is then the median over the pairs of one repeat")
    p.add_argument("--wait-idle", type=float, default=120.0,
                   help="before each run, wait up to this many s for idle cores")
    args = p.parse_args(argv)
    os.makedirs(args.outdir, exist_ok=True)
    failed = []
    if not args.only_print:
        plan = []
        for series in args.series.split(","):
            if series == "quick":
                plan += QUICK
            elif series in SERIES:
                plan += [(series, h) for h in SERIES[series]["sizes"]]
            else:
                p.error(f"--series: unknown series {series!r} (choose from "
                        f"{', '.join(SERIES)}, quick)")
        for series, size in plan:
            for solver in args.solvers.split(","):
                direct_min = SERIES[series].get("direct_min_size", 0.0)
                if solver in ("mumps", "lagged_lu") and size < direct_min:
                    continue
                for repeat in range(args.repeats):
                    for ranks in (int(n) for n in args.ranks.split(",")):
                        if not run_one(series, size, ranks, solver, args.outdir, args.reuse,
                                       args.wait_idle, repeat):
                            failed.append(f"{series} h = {size:g} m, {ranks} rank(s), {solver}")
    runs = load(args.outdir)
    if not runs:
        print(f"no results in {args.outdir}")
        return 1
    for problem, group in runs.items():
        print(f"\n## {problem}\n")
        print(table(group))
    slow = sorted({r["linear_algebra"]["blas"] for g in runs.values() for r in g
                   if r.get("linear_algebra") and environment.blas_warning(r["linear_algebra"])})
    if slow:
        print(f"\nWARNING: runs on a slow BLAS ({', '.join(slow)}): their timings are not "
              "representative (scripts/setup.sh installs libopenblas0-serial)")
    if failed:
        print(f"\n{len(failed)} run(s) failed and are not in the tables: " + "; ".join(failed))
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main())
