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


def _dg0_space(mesh, shape):
    if shape == ():
        return compat.scalar_space(mesh, "DG", 0)
    if compat.LEGACY:
        if len(shape) == 1:
            return fem.VectorFunctionSpace(mesh, ("DG", 0), dim=shape[0])
        return fem.TensorFunctionSpace(mesh, ("DG", 0), shape=shape)
    return fem.functionspace(mesh, ("DG", 0, shape))


class RunWriter:
    """Writes one run's results into ``outdir`` (created on rank 0)."""

    def __init__(self, outdir: str, problem_name: str, comm):
        self.outdir, self.comm = outdir, comm
        if comm.rank == 0:
            os.makedirs(outdir, exist_ok=True)
        comm.barrier()
        self.xdmf_path = os.path.join(outdir, f"{problem_name}.xdmf")
        self._xdmf = None
        self._csv = None
        self._csv_writer = None
        self._cell_fields = {}
        self.rows: list[dict] = []

    # --- fields -------------------------------------------------------
    def _setup_fields(self, sim):
        mesh = sim.mesh
        self._xdmf = compat.xdmf_file(self.comm, self.xdmf_path, "w")
        self._xdmf.write_mesh(mesh)
        self._u_out = fem.Function(compat.vector_space(mesh, 1, dim=sim.V.dofmap.index_map_bs),
                                   name="displacement")
        self._v_out = fem.Function(self._u_out.function_space, name="velocity")
        self._v_work = fem.Function(sim.V)
        weights = compat.quadrature_weights(mesh, sim.qp.degree)
        self._qw = weights / weights.sum()
        for name in sim.field_names:
            shape = tuple(sim.qp.functions[name].ufl_shape)
            V0 = _dg0_space(mesh, shape)
            self._cell_fields[name] = (fem.Function(V0, name=name), compat.cell_dofs(V0), shape)

    def write_fields(self, sim, t: float) -> None:
        """Displacement (P1) and cell averages of every output field at time t."""
        if self._xdmf is None:
            self._setup_fields(sim)
        self._u_out.interpolate(sim.u)
        self._xdmf.write_function(self._u_out, t)
        if sim.dt_prev:   # velocity of the last step, (u − u_{n−1})/Δt
            sim.step_velocity(self._v_work.x.array)
            self._v_out.interpolate(self._v_work)
            self._xdmf.write_function(self._v_out, t)
        nqp = sim.qp.nqp
        for name, (f0, dofs0, shape) in self._cell_fields.items():
            qf = sim.qp.functions[name]
            bs = int(np.prod(shape)) if shape else 1
            qd = sim.qp._dofs[shape]
            vals = qf.x.array.reshape(-1, bs)[qd.ravel()].reshape(len(qd), nqp, bs)
            avg = np.einsum("cqb,q->cb", vals, self._qw)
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
        """PNG line plot of two history columns (rank 0); ``marks``: label -> (x, y) points."""
        if self.comm.rank != 0 or not self.rows:
            return
        import matplotlib
        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
        x = [r[x_key] for r in self.rows]
        y = [r[y_key] for r in self.rows]
        fig, ax = plt.subplots(figsize=(5.5, 4.0))
        ax.plot(x, y, "-", lw=1.5)
        for label, (mx, my) in (marks or {}).items():
            ax.plot([mx], [my], "o", label=label)
        if marks:
            ax.legend()
        ax.set_xlabel(xlabel)
        ax.set_ylabel(ylabel)
        ax.set_title(title)
        ax.grid(True, alpha=0.3)
        fig.tight_layout()
        fig.savefig(os.path.join(self.outdir, filename), dpi=120)
        plt.close(fig)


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
