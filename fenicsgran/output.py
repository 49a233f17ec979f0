"""Run output: XDMF fields, ``history.csv``, ``summary.json`` and PNG plots.

Everything is written as the run goes, so that a run that stops early (or
crashes) leaves readable results: the CSV is flushed after every step, the
XDMF file is complete after every write (dolfinx rewrites its XML each time),
and ``summary.json`` is written at the end with ``"converged"`` telling
whether the run reached its end time.  Only rank 0 writes the CSV, JSON and
PNG files; XDMF writing is collective.
"""
from __future__ import annotations

import csv
import json
import logging
import os

import numpy as np
from dolfinx import fem

from fenicsgran import compat

log = logging.getLogger(__name__)


class RunWriter:
    """Writes one run's results into ``outdir`` (created on rank 0).

    Fields come from a driver (:class:`fenicsgran.driver.Driver`): its
    :meth:`~fenicsgran.driver.Driver.nodal_fields`, written at degree 1 under
    their own names, and the cell averages of its quadrature-point fields
    ``driver.field_names`` (``driver.qp``), weighted by the quadrature weights.
    """

    def __init__(self, outdir: str, problem_name: str, comm):
        self.outdir, self.comm = outdir, comm
        if comm.rank == 0:
            os.makedirs(outdir, exist_ok=True)
        comm.barrier()
        self.xdmf_path = os.path.join(outdir, f"{problem_name}.xdmf")
        self._xdmf = None
        self._csv = None
        self._csv_writer = None
        self._nodal = {}
        self._cell_fields = {}
        self.rows: list[dict] = []

    # --- fields -------------------------------------------------------
    def _setup_fields(self, driver):
        mesh = driver.mesh
        self._xdmf = compat.xdmf_file(self.comm, self.xdmf_path, "w")
        self._xdmf.write_mesh(mesh)
        self._qw = driver.qp.weights / driver.qp.weights.sum()
        for name in driver.field_names:
            shape = tuple(driver.qp.functions[name].ufl_shape)
            V0 = compat.dg0_space(mesh, shape)
            self._cell_fields[name] = (fem.Function(V0, name=name), compat.cell_dofs(V0), shape)

    def _degree_one(self, f):
        """A degree-1 Lagrange Function of f's shape, named as f (made once per name)."""
        name = f.name
        if name not in self._nodal:
            mesh = f.function_space.mesh
            shape = tuple(f.ufl_shape)
            V1 = (compat.scalar_space(mesh, "Lagrange", 1) if shape == ()
                  else compat.vector_space(mesh, 1, dim=shape[0]))
            self._nodal[name] = fem.Function(V1, name=name)
        return self._nodal[name]

    def write_fields(self, driver, t: float) -> None:
        """The driver's nodal fields (degree 1) and cell averages of its output fields at time t."""
        if self._xdmf is None:
            self._setup_fields(driver)
        for f in driver.nodal_fields():
            out = self._degree_one(f)
            out.interpolate(f)
            self._xdmf.write_function(out, t)
        for name, (f0, dofs0, shape) in self._cell_fields.items():
            bs = int(np.prod(shape)) if shape else 1
            avg = np.einsum("cqb,q->cb", driver.qp.cell_values(name), self._qw)
            f0.x.array.reshape(-1, bs)[dofs0.ravel()] = avg
            self._xdmf.write_function(f0, t)

    # --- history ------------------------------------------------------
    def append_history(self, row: dict) -> None:
        self.rows.append(row)
        if self.comm.rank != 0:
            return
        if self._csv is None:
            self._csv = open(os.path.join(self.outdir, "history.csv"), "w", newline="")
            self._csv_writer = csv.DictWriter(self._csv, fieldnames=list(row))
            self._csv_writer.writeheader()
        self._csv_writer.writerow({k: (f"{v:.10g}" if isinstance(v, float) else v) for k, v in row.items()})
        self._csv.flush()

    def close(self) -> None:
        if self._xdmf is not None:
            self._xdmf.close()
            self._xdmf = None
        if self._csv is not None:
            self._csv.close()
            self._csv = None

    # --- summary and plots -------------------------------------------
    def write_summary(self, summary: dict) -> None:
        if self.comm.rank == 0:
            path = os.path.join(self.outdir, "summary.json")
            tmp = path + ".tmp"
            with open(tmp, "w") as fh:
                json.dump(_jsonable(summary), fh, indent=2)
            os.replace(tmp, path)

    def plot(self, x_key: str, y_key: str, filename: str, xlabel: str, ylabel: str,
             title: str = "", marks: dict | None = None) -> None:
        """PNG line plot of two history columns (rank 0); see :func:`fenicsgran.plotting.history_plot`."""
        from fenicsgran.plotting import history_plot
        history_plot(self, x_key, y_key, filename, xlabel, ylabel, title, marks)


def _jsonable(obj):
    if isinstance(obj, dict):
        return {str(k): _jsonable(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [_jsonable(v) for v in obj]
    if isinstance(obj, (np.floating, np.integer)):
        return obj.item()
    if isinstance(obj, np.ndarray):
        return obj.tolist()
    if isinstance(obj, float) and not np.isfinite(obj):
        return None
    return obj
