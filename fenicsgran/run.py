"""One run from a resolved configuration: build, drive, write; the summary's contract.

:func:`execute` is what ``fenicsgran run`` calls: it builds the material and
the problem (mesh, collective), picks the problem's driver from the registry,
runs it through a :class:`~fenicsgran.output.RunWriter` and writes
``summary.json``.  It knows no field of any driver: drivers implement
:class:`fenicsgran.driver.Driver`.
"""

from __future__ import annotations

import logging
import time

from mpi4py import MPI

from fenicsgran import environment, registry, timers
from fenicsgran.output import RunWriter
from fenicsgran.schema import ConfigError

log = logging.getLogger(__name__)

PHASE_TIMERS = {
    "newton_solves_s": "fenicsgran: solve",
    "residual_assembly_s": "fenicsgran: residual assembly",
    "jacobian_assembly_s": "fenicsgran: Jacobian assembly",
    "preconditioner_assembly_s": "fenicsgran: preconditioner assembly",
    "state_commit_s": "fenicsgran: commit",
    "observables_s": "fenicsgran: observe",
    "field_output_s": "fenicsgran: field output",
}
"""``summary.json`` ``timings`` keys and the :mod:`fenicsgran.timers` regions they total."""


def _timer_totals() -> dict:
    """This process's running totals (s) of the :data:`PHASE_TIMERS` regions."""
    return {key: timers.total(name)[1] for key, name in PHASE_TIMERS.items()}


def phase_timings(comm, before: dict, setup_s: float, run_s: float, results_s: float) -> dict:
    """Where a run's wall time went (s, the largest over the ranks; collective; with ``comm``
    None this rank's own, for a run that an exception ended on some ranks only).

    ``setup_s`` (mesh, forms, solver), ``run_s`` (the driver's loop), ``results_s`` (the
    summary's results), and, inside the loop, the :data:`PHASE_TIMERS` regions that ran:
    the Newton solves (with their residual and Jacobian assemblies; the rest of a solve is
    the linear solves and the line search), the commit of the quadrature-point state, the
    observables of each step and the XDMF field writes.  Totals since ``before`` (taken by
    :func:`_timer_totals` at the start), so that runs in one process do not add up.
    """
    now = _timer_totals()
    out = {"setup_s": setup_s, "run_s": run_s, "results_s": results_s}
    out.update({key: now[key] - before[key] for key in PHASE_TIMERS})
    # the same keys on every rank (one reduction each), then drop the regions no rank ran
    if comm is not None:
        out = {key: comm.allreduce(float(value), op=MPI.MAX) for key, value in out.items()}
    return {key: v for key, v in out.items() if key not in PHASE_TIMERS or v > 0.0}


def execute(cfg, outdir: str, comm) -> dict:
    """Build the problem, run it, write every output; returns summary.json's content (collective).

    Whatever happens after the mesh is built, the history and fields written
    so far stay on disk and ``summary.json`` is written, with
    ``"converged": false`` if the run did not reach its end (an exception is
    re-raised after that).  A rank other than 0 that fails (the command line then aborts the
    job) writes the summary too, with ``written_by_rank``, unless rank 0 has written one: rank
    0 may be waiting in a collective operation that never completes.  When every rank fails,
    rank 0's summary replaces the other's.
    """
    start = time.perf_counter()
    timers_before = _timer_totals()
    linear_algebra = environment.linear_algebra_info()
    log.info(
        "linear algebra: BLAS %s (%s threads per process), PETSc %s, MUMPS %s",
        linear_algebra["blas"],
        linear_algebra["blas_threads"] or "?",
        linear_algebra["petsc"],
        linear_algebra["mumps"],
    )
    warning = environment.blas_warning(linear_algebra)
    if warning:
        log.warning(warning)
    problem = registry.build_problem(cfg, comm)
    writer = RunWriter(outdir, cfg.problem, comm)
    mesh = problem.mesh
    cells = comm.allreduce(mesh.topology.index_map(mesh.topology.dim).size_local)
    summary = {
        "problem": cfg.problem,
        "model": cfg.model,
        "config": cfg.as_dict(),
        "mesh": {"cells": cells, "dofs": None},
        "mpi_ranks": comm.size,
        "linear_solver": None,
        "linear_algebra": linear_algebra,
        "steps": 0,
        "newton_iterations": 0,
        "wall_time_s": None,
        "converged": False,
        "stop_reason": None,
        "final_time": 0.0,
        "results": {},
    }
    driver, failed = None, False
    run_start = time.perf_counter()
    try:
        driver = registry.driver_class(cfg)(cfg, problem, comm)
        summary["mesh"]["dofs"] = driver.n_dofs
        summary["linear_solver"] = driver.linear_solver
        log.info(
            "%s with %s: %d cells, %d dofs, %d rank(s), %s",
            cfg.problem,
            cfg.model,
            cells,
            driver.n_dofs,
            comm.size,
            driver.linear_solver,
        )
        run_start = time.perf_counter()
        stats = driver.run(writer)
        run_end = time.perf_counter()
        summary.update(
            steps=stats.steps,
            newton_iterations=stats.newton_iterations,
            converged=stats.converged,
            final_time=stats.final_time,
            stop_reason=stats.stop_reason or "end of the run reached",
        )
        if stats.interrupted:
            summary["signal"] = stats.interrupted
            # a scheduler (or Open MPI 4's mpirun, 1 s after its SIGTERM) may kill the run
            # while its results are computed: the summary of the stop first, then the full one
            writer.write_summary(dict(summary, wall_time_s=time.perf_counter() - start,
                                      results_note="interrupted: the results were still being "
                                                   "computed when this summary was written"))
        summary["results"] = problem.results(driver)
        summary["timings"] = phase_timings(
            comm,
            timers_before,
            setup_s=run_start - start,
            run_s=run_end - run_start,
            results_s=time.perf_counter() - run_end,
        )
        log.info(
            "time (s): %s",
            ", ".join(f"{k[:-2].replace('_', ' ')} {v:.1f}" for k, v in summary["timings"].items()),
        )
        summary["unused_petsc_options"] = sorted(
            set(driver.unused_options()) | set(environment.unused_petsc_options())
        )
    except BaseException as e:
        config_error = isinstance(e, ConfigError)   # found on every rank, after the mesh
        failed = not config_error and comm.rank != 0
        if driver is not None:
            summary.update(steps=driver.step_count, newton_iterations=driver.total_newton,
                           final_time=driver.t)
        summary.update(
            converged=False,
            stop_reason=f"config error: {e}" if config_error else "aborted by an exception",
            error=f"run aborted by an exception on rank {comm.rank} ({type(e).__name__}: {e}); "
                  "results so far are in history.csv",
            timings=phase_timings(None, timers_before, setup_s=run_start - start,
                                  run_s=time.perf_counter() - run_start, results_s=0.0),
        )
        if failed:
            summary["written_by_rank"] = comm.rank
        raise
    finally:
        summary["wall_time_s"] = time.perf_counter() - start
        try:
            writer.close()
        finally:   # the summary also when closing fails
            writer.write_summary(summary, unless_written=failed)
    if cfg.output.plots and not summary.get("signal"):
        problem.plots(writer, summary["results"])
    return summary
