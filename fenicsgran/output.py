"""Run output: XDMF fields, ``history.csv``, ``summary.json`` and PNG plots.

Everything is written as the run goes, so that whatever ends a run (normal
end, divergence, a signal, a crash, SIGKILL) leaves what was written so far
readable: the CSV is flushed after every step; each field write goes into an
XDMF/HDF5 pair of its own in ``.fields/`` (never into a file that holds earlier
writes: a kill in the middle of an HDF5 append can corrupt the whole file's
metadata), and once that pair is closed ``PROBLEM.xdmf`` is replaced atomically
by one that lists every completed write; when the run ends (also by an error or
a caught signal) the writes are merged into ``PROBLEM.h5`` and the XDMF pointed at
it, each file again replaced atomically, so a kill at any moment leaves an XDMF
whose data are all on disk.  ``summary.json`` is written to a temporary file and
renamed, so it is always complete (when the disk is full the error is reported
and the previous file kept).  Only rank 0 writes the CSV, JSON and PNG files
and the XDMF it publishes; the field writes are collective.

Each run records the files it writes in ``.fenicsgran-run`` (the manifest);
:func:`prepare_outdir` uses it so that a reused output directory never mixes
two runs.
"""

from __future__ import annotations

import csv
import glob
import json
import logging
import os
import re
import shutil
import xml.etree.ElementTree as ET

import numpy as np
from dolfinx import fem

from fenicsgran import compat, timers

log = logging.getLogger(__name__)


MANIFEST = ".fenicsgran-run"
"""The file of an output directory listing the files the last run wrote there."""

RUN_FILES = ("summary.json", "history.csv")
"""Files that mark a directory as holding a run's results."""

WORK_DIR = ".fields"
"""Subdirectory of an output directory holding the field writes of a running (or killed) run,
one XDMF/HDF5 pair per write, until they are merged into ``PROBLEM.h5``."""

MIN_FREE_BYTES = 16 * 2**20
"""Free space an output directory needs before a run starts (16 MiB)."""


class OutputDirError(Exception):
    """The output directory cannot take the run (one-line message; the CLI exits with code 2)."""


def _check_outdir_rank0(outdir: str, overwrite: bool) -> str | None:
    """The problem with ``outdir`` as one line, or None; clears the files of an earlier run."""
    if os.path.exists(outdir) and not os.path.isdir(outdir):
        return f"output directory {outdir!r} exists and is not a directory"
    try:
        os.makedirs(outdir, exist_ok=True)
    except OSError as e:
        return f"output directory {outdir!r} cannot be created: {e.strerror}"
    probe = os.path.join(outdir, ".fenicsgran-write-test")
    try:
        with open(probe, "w") as fh:
            fh.write("x")
        os.remove(probe)
    except OSError as e:
        return f"output directory {outdir!r} is not writable: {e.strerror}"
    free = shutil.disk_usage(outdir).free
    if free < MIN_FREE_BYTES:
        return (f"output directory {outdir!r} has only {free / 2**20:.1f} MiB free "
                f"(at least {MIN_FREE_BYTES // 2**20} MiB needed)")
    manifest = os.path.join(outdir, MANIFEST)
    if os.path.isfile(manifest):
        with open(manifest) as fh:
            owned = [line.strip() for line in fh if line.strip()]
    else:
        foreign = [
            f for f in sorted(os.listdir(outdir)) if f in RUN_FILES or f.endswith((".xdmf", ".h5"))
        ]
        if foreign and not overwrite:
            return (
                f"output directory {outdir!r} holds results of another run "
                f"({', '.join(foreign[:4])}): choose another -o, or pass --overwrite to replace "
                "them"
            )
        owned = foreign   # (not the directory's PNGs: a user's own pictures are not ours)
    for name in owned + [MANIFEST]:
        path = os.path.join(outdir, os.path.basename(name))
        # (with the temporary files of a run killed mid-rename, a failing rank's .tmpN too)
        for leftover in (path, path + ".tmp", *glob.glob(glob.escape(path) + ".tmp[0-9]*")):
            if os.path.isfile(leftover):
                os.remove(leftover)
    if owned or overwrite:
        shutil.rmtree(os.path.join(outdir, WORK_DIR), ignore_errors=True)
    return None


def prepare_outdir(outdir: str, comm, overwrite: bool = False) -> None:
    """Check ``outdir`` before anything is built, and clear an earlier run's files (collective).

    Refused (:class:`OutputDirError`): a path that is not a directory or cannot
    be created, a directory that is not writable or has less than
    :data:`MIN_FREE_BYTES` free, and one holding results of a run that left no
    manifest (unless ``overwrite``).  The files listed in the manifest of an
    earlier fenicsgran run are removed.
    """
    problem = _check_outdir_rank0(outdir, overwrite) if comm.rank == 0 else None
    problem = comm.bcast(problem, root=0)
    if problem:
        raise OutputDirError(problem)


_AXES = "xyz"


def field_components(name: str, shape: tuple) -> list:
    """(label, flat index) of the components a field is written as when its shape is not the
    mesh's: ``stress_xx``, ``stress_yy``, ``stress_zz``, ``stress_xy``, ``stress_xz``,
    ``stress_yz`` of a symmetric 3×3 tensor (x, y, z: the mesh's axes, then the out-of-plane
    one; r, z, θ in the meridian), ``name_x`` … of a vector."""
    if len(shape) == 1:
        return [(f"{name}_{_AXES[i]}", i) for i in range(shape[0])]
    n = shape[0]
    pairs = [(i, i) for i in range(n)] + [(i, j) for i in range(n) for j in range(i + 1, n)]
    return [(f"{name}_{_AXES[i]}{_AXES[j]}", i * n + j) for i, j in pairs]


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
        self._stem = problem_name
        self.xdmf_path = os.path.join(outdir, f"{problem_name}.xdmf")
        self.h5_path = os.path.join(outdir, f"{problem_name}.h5")
        self._work_dir = os.path.join(outdir, WORK_DIR)
        self._published: list[str] = []   # the completed writes' HDF5 files
        self._index = None                # the published XDMF tree (rank 0)
        self._xdmf_ready = False
        self._csv = None
        self._csv_writer = None
        self._nodal = {}
        self._cell_fields = {}
        self._registered: set = set()
        self.rows: list[dict] = []

    def register(self, filename: str, any_rank: bool = False) -> None:
        """Record a file this run writes in ``outdir`` (rank 0 appends it to the manifest; with
        ``any_rank`` this rank, one that failed)."""
        if (self.comm.rank != 0 and not any_rank) or filename in self._registered:
            return
        self._registered.add(filename)
        with open(os.path.join(self.outdir, MANIFEST), "a") as fh:
            fh.write(filename + "\n")

    # --- fields -------------------------------------------------------
    def _setup_fields(self, driver):
        mesh = driver.mesh
        self.register(os.path.basename(self.xdmf_path))
        self.register(os.path.basename(self.h5_path))
        if self.comm.rank == 0:
            shutil.rmtree(self._work_dir, ignore_errors=True)   # no write of another run
            os.makedirs(self._work_dir)
        # PROBLEM.h5 holds the mesh from the start (dolfinx's reader opens the HDF5 file named
        # as the XDMF file) and is not written again until the writes are merged into it; the
        # pair is written in .fields and moved out once closed
        mesh_part = os.path.join(self._work_dir, f"{self._stem}.mesh.xdmf")
        with compat.xdmf_file(self.comm, mesh_part, "w") as xdmf:
            xdmf.write_mesh(mesh)
        self.comm.barrier()
        self._collectively(self._publish_mesh, mesh_part)
        self._xdmf_ready = True
        self._qw = driver.qp.weights / driver.qp.weights.sum()
        gdim = mesh.geometry.dim
        for name in driver.field_names:
            shape = tuple(driver.qp.functions[name].ufl_shape)
            if shape in ((), (gdim,), (gdim, gdim)):
                V0 = compat.dg0_space(mesh, shape)
                self._cell_fields[name] = (fem.Function(V0, name=name), compat.cell_dofs(V0),
                                           shape, name, None)
                continue
            # a 3×3 tensor on a 1D/2D mesh: dolfinx 0.5 writes such a cellwise field as vertex
            # samples (each vertex takes the last cell's value: a shift of up to a cell, which
            # depends on the partition), so it is written as scalar cell fields, one for each
            # component (the symmetric tensors' upper triangle), on every dolfinx version
            V0 = compat.dg0_space(mesh, ())
            for label, index in field_components(name, shape):
                self._cell_fields[label] = (fem.Function(V0, name=label), compat.cell_dofs(V0),
                                            shape, name, index)

    def _degree_one(self, f):
        """A degree-1 Lagrange Function of f's shape, named as f (made once per name)."""
        name = f.name
        if name not in self._nodal:
            mesh = f.function_space.mesh
            shape = tuple(f.ufl_shape)
            V1 = (
                compat.scalar_space(mesh, "Lagrange", 1)
                if shape == ()
                else compat.vector_space(mesh, 1, dim=shape[0])
            )
            self._nodal[name] = fem.Function(V1, name=name)
        return self._nodal[name]

    def write_fields(self, driver, t: float) -> None:
        """The driver's nodal fields (degree 1) and cell averages of its output fields at time t.

        Collective.  The write goes into a new XDMF/HDF5 pair in ``.fields/`` (with the
        mesh), which is closed before ``PROBLEM.xdmf`` is replaced by one that lists it.
        """
        with timers.region("fenicsgran: field output"):
            if not self._xdmf_ready:
                self._setup_fields(driver)
            part = os.path.join(self._work_dir, f"{self._stem}.{len(self._published):05d}.xdmf")
            with compat.xdmf_file(self.comm, part, "w") as xdmf:
                xdmf.write_mesh(driver.mesh)
                self.write_fields_to(xdmf, driver, t)
            self.comm.barrier()   # every rank's part of the pair is closed
            # listed for the merge before the index names it: whatever the index holds, the
            # merge finds (and the count numbers the next write, on every rank)
            self._published.append(os.path.splitext(part)[0] + ".h5")
            self._collectively(self._publish, part)

    def write_fields_to(self, xdmf, driver, t: float) -> None:
        """Write the fields of :meth:`write_fields` into an open XDMF file (collective); the
        caller owns the file (the output bench compares a kept-open file with the crash-safe
        one).  The first call also sets up the writer's own output file and functions."""
        if not self._xdmf_ready:
            self._setup_fields(driver)
        for f in driver.nodal_fields():
            out = self._degree_one(f)
            out.interpolate(f)
            xdmf.write_function(out, t)
        averages = {}
        for f0, dofs0, shape, name, index in self._cell_fields.values():
            if name not in averages:
                averages[name] = np.einsum("cqb,q->cb", driver.qp.cell_values(name), self._qw)
            avg = averages[name]
            if index is None:
                bs = int(np.prod(shape)) if shape else 1
                f0.x.array.reshape(-1, bs)[dofs0.ravel()] = avg
            else:
                f0.x.array[dofs0.ravel()] = avg[:, index]
            xdmf.write_function(f0, t)

    def _collectively(self, publish, part: str) -> None:
        """``publish(part)`` on rank 0; an error there is raised on every rank (collective), so
        that no rank goes on to the next write while rank 0 has failed."""
        error = None
        if self.comm.rank == 0:
            try:
                publish(part)
            except Exception as e:   # reported on every rank below
                error = f"{type(e).__name__}: {e}"
        error = self.comm.bcast(error, root=0)
        if error:
            raise OSError(f"publishing the field write {os.path.basename(part)} failed: {error}")

    def _publish_mesh(self, mesh_part: str) -> None:
        """Move the closed mesh pair's HDF5 file to ``PROBLEM.h5`` and publish its XDMF, pointed
        at it, as the index (rank 0)."""
        with open(mesh_part) as fh:   # dolfinx 0.5 declares xi as http://, 0.9 as https://
            uri = re.search(r'xmlns:xi="([^"]+)"', fh.read())
        if uri:
            ET.register_namespace("xi", uri.group(1))
        os.replace(os.path.splitext(mesh_part)[0] + ".h5", self.h5_path)
        self._index = ET.parse(mesh_part)
        _repoint(self._index, lambda _: os.path.basename(self.h5_path))
        self._replace_xdmf()

    def _publish(self, part: str) -> None:
        """Add the closed write ``part`` (an XDMF file in ``.fields/``) to the published XDMF and
        replace ``PROBLEM.xdmf`` by it (rank 0, atomic rename): its time grids join the
        temporal collections of the index, whose mesh is the one in ``PROBLEM.h5``."""
        h5_name = os.path.splitext(os.path.basename(part))[0] + ".h5"
        tree = ET.parse(part)
        _repoint(tree, lambda _: f"{WORK_DIR}/{h5_name}")
        domain = self._index.getroot().find("Domain")
        series = {g.get("Name"): g for g in domain.findall("Grid")
                  if g.get("GridType") == "Collection"}
        for grid in tree.getroot().find("Domain").findall("Grid"):
            if grid.get("GridType") != "Collection":
                continue   # the write's copy of the mesh
            if grid.get("Name") in series:
                series[grid.get("Name")].extend(list(grid))
            else:
                domain.append(grid)
        self._replace_xdmf()

    def _replace_xdmf(self) -> None:
        """Write the index to ``PROBLEM.xdmf.tmp``, flush it to the disk and rename it."""
        tmp = self.xdmf_path + ".tmp"
        ET.indent(self._index, space="  ")
        with open(tmp, "wb") as fh:
            self._index.write(fh, xml_declaration=True, encoding="utf-8")
            fh.flush()
            os.fsync(fh.fileno())
        os.replace(tmp, self.xdmf_path)

    def _merge_writes(self) -> None:
        """Merge the published writes into ``PROBLEM.h5`` and point the XDMF at it (rank 0):
        the new HDF5 is complete (renamed from a temporary file) before the XDMF that names it
        replaces the one naming the writes, which are removed last.  If the merge fails (no
        h5py, a full disk, two writes at the same time) the writes stay where the XDMF finds
        them."""
        try:
            import h5py

            tmp = self.h5_path + ".tmp"
            with h5py.File(tmp, "w") as merged:
                for part in [self.h5_path, *self._published]:
                    with h5py.File(part, "r") as h5:
                        _merge_group(h5, merged)   # the mesh, then every write's fields
            with open(tmp, "rb+") as fh:
                os.fsync(fh.fileno())
            os.replace(tmp, self.h5_path)
        except Exception as e:   # the writes stay readable where they are
            log.warning("the field writes stay in %s (merging them into %s failed: %s)",
                        self._work_dir, os.path.basename(self.h5_path), e)
            try:
                os.remove(self.h5_path + ".tmp")
            except OSError:
                pass
            return
        _repoint(self._index, lambda _: os.path.basename(self.h5_path))
        self._replace_xdmf()
        shutil.rmtree(self._work_dir, ignore_errors=True)

    # --- history ------------------------------------------------------
    def append_history(self, row: dict) -> None:
        """Append one row to ``history.csv`` (rank 0 writes and flushes it; every rank keeps it)."""
        self.rows.append(row)
        if self.comm.rank != 0:
            return
        if self._csv is None:
            self.register("history.csv")
            self._csv = open(os.path.join(self.outdir, "history.csv"), "w", newline="")
            self._csv_writer = csv.DictWriter(self._csv, fieldnames=list(row))
            self._csv_writer.writeheader()
        self._csv_writer.writerow(
            {k: (f"{v:.10g}" if isinstance(v, float) else v) for k, v in row.items()}
        )
        self._csv.flush()

    def close(self) -> None:
        """Close the history file and merge the field writes into ``PROBLEM.h5`` (rank 0 alone:
        not collective, so that it also runs when another rank failed)."""
        if self._csv is not None:
            self._csv.close()
            self._csv = None
        if self.comm.rank == 0 and self._index is not None and self._published:
            with timers.region("fenicsgran: field output"):
                self._merge_writes()
            self._published = []

    # --- summary and plots -------------------------------------------
    def write_summary(self, summary: dict, unless_written: bool = False) -> bool:
        """Write ``summary.json`` atomically (rank 0); False (logged) if it could not be
        written, in which case any previous complete file is kept and no temporary file is left.

        ``unless_written``: this rank (not 0), which failed, writes it if rank 0 has not: rank 0
        may wait in a collective operation that never completes.  Each rank writes its own
        temporary file and the rename is atomic, so the file is complete; rank 0 always
        replaces it, so that when every rank fails its summary is the one kept."""
        path = os.path.join(self.outdir, "summary.json")
        if self.comm.rank != 0 and not (unless_written and not os.path.exists(path)):
            return True
        self.register("summary.json", unless_written)
        tmp = path + (".tmp" if self.comm.rank == 0 else f".tmp{self.comm.rank}")
        try:
            text = json.dumps(_jsonable(summary), indent=2)
            with open(tmp, "w") as fh:
                fh.write(text)
                fh.flush()
                os.fsync(fh.fileno())
            os.replace(tmp, path)
            return True
        except OSError as e:
            log.error(
                "summary.json could not be written (%s): %s",
                e.strerror or e,
                "the previous one is kept" if os.path.isfile(path) else "none is left",
            )
            try:
                os.remove(tmp)
            except OSError:
                pass
            return False

    def plot(
        self,
        x_key: str,
        y_key: str,
        filename: str,
        xlabel: str,
        ylabel: str,
        title: str = "",
        marks: dict | None = None,
    ) -> None:
        """PNG plot of two history columns (rank 0): :func:`fenicsgran.plotting.history_plot`."""
        from fenicsgran.plotting import history_plot

        history_plot(self, x_key, y_key, filename, xlabel, ylabel, title, marks)


def _repoint(tree, h5_file) -> None:
    """Point every HDF data item ``FILE.h5:/path`` of an XDMF tree at ``h5_file(FILE.h5)``."""
    for item in tree.iter("DataItem"):
        if item.get("Format") == "HDF" and item.text and ":" in item.text:
            name, path = item.text.strip().split(":", 1)
            item.text = f"{h5_file(name)}:{path}"


def _merge_group(src, dst) -> None:
    """Copy the datasets of the HDF5 group ``src`` into ``dst`` (recursively).  A write's copy of
    the mesh (``/Mesh``), which ``dst`` has, is left out; any other dataset ``dst`` has already
    (two writes at the same time) is a ValueError, not a silent loss of one of them."""
    for key, item in src.items():
        if hasattr(item, "keys"):   # a group
            _merge_group(item, dst.require_group(key))
        elif key not in dst:
            src.copy(item, dst, name=key)
        elif not item.name.startswith("/Mesh/"):
            raise ValueError(f"two field writes hold {item.name}")


def _jsonable(obj):
    """A copy of ``obj`` that ``json.dumps`` writes as strict JSON: numpy scalars and arrays as
    Python numbers and lists, NaN and ±inf (also inside arrays) as null."""
    if isinstance(obj, dict):
        return {str(k): _jsonable(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [_jsonable(v) for v in obj]
    if isinstance(obj, (np.floating, np.integer, np.bool_)):
        return _jsonable(obj.item())
    if isinstance(obj, np.ndarray):
        return _jsonable(obj.tolist())
    if isinstance(obj, float) and not np.isfinite(obj):
        return None
    return obj
