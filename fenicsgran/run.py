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

from fenicsgran import environment, registry
from fenicsgran.output import RunWriter

log = logging.getLogger(__name__)


def execute(cfg, outdir: str, comm) -> dict:
    """Build the problem, run it, write every output; returns summary.json's content (collective).

    Whatever happens after the mesh is built, the history and fields written
    so far stay on disk and ``summary.json`` is written, with
    ``"converged": false`` if the run did not reach its end (an exception is
    re-raised after that).
    """
    start = time.perf_counter()
    linear_algebra = environment.linear_algebra_info()
    log.info(
        "linear algebra: BLAS %s, PETSc %s, MUMPS %s",
        linear_algebra["blas"],
        linear_algebra["petsc"],
        linear_algebra["mumps"],
    )
    warning = environment.reference_blas_warning(linear_algebra)
    if warning:
        log.warning(warning)
    problem = registry.build_problem(cfg, comm)
    writer = RunWriter(outdir, cfg.problem, comm)
    driver = registry.driver_class(cfg)(cfg, problem, comm)
    mesh = problem.mesh
    cells = comm.allreduce(mesh.topology.index_map(mesh.topology.dim).size_local)
    summary = {
        "problem": cfg.problem,
        "model": cfg.model,
        "config": cfg.as_dict(),
        "mesh": {"cells": cells, "dofs": driver.n_dofs},
        "mpi_ranks": comm.size,
        "linear_solver": driver.linear_solver,
        "linear_algebra": linear_algebra,
        "steps": 0,
        "newton_iterations": 0,
        "wall_time_s": None,
        "converged": False,
        "stop_reason": None,
        "final_time": 0.0,
        "results": {},
    }
    log.info(
        "%s with %s: %d cells, %d dofs, %d rank(s), %s",
        cfg.problem,
        cfg.model,
        cells,
        driver.n_dofs,
        comm.size,
        driver.linear_solver,
    )
    try:
        stats = driver.run(writer)
        summary.update(
            steps=stats.steps,
            newton_iterations=stats.newton_iterations,
            converged=stats.converged,
            final_time=stats.final_time,
            stop_reason=stats.stop_reason or "end of the run reached",
        )
        if stats.interrupted:
            summary["signal"] = stats.interrupted
        summary["results"] = problem.results(driver)
        summary["unused_petsc_options"] = sorted(
            set(driver.unused_options()) | set(environment.unused_petsc_options())
        )
    except BaseException:
        summary.update(
            steps=driver.step_count,
            newton_iterations=driver.total_newton,
            converged=False,
            final_time=driver.t,
            stop_reason="aborted by an exception",
            error="run aborted by an exception; results so far are in history.csv",
        )
        raise
    finally:
        summary["wall_time_s"] = time.perf_counter() - start
        writer.close()
        writer.write_summary(summary)
    if cfg.output.plots and not summary.get("signal"):
        problem.plots(writer, summary["results"])
    return summary
