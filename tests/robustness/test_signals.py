"""Whatever ends a run, the fields written so far stay readable and no rank hangs.

Each test starts a real run, waits until the first field write is on disk
(a ``<Time`` entry in the XDMF), then sends a signal — SIGTERM, SIGINT to
mpirun, SIGINT to one rank only, SIGKILL — and reads the files back with
dolfinx's XDMF reader and h5py.
"""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time

import pytest

pytestmark = pytest.mark.mpi

LONG_RUN = [
    "run",
    "biaxial",
    "--quiet",
    "--set",
    "mesh.size=0.1",
    "--set",
    "loading.steps=2000",
    "--set",
    "output.xdmf_every=1",
]


def _start(cmd, env=None):
    full = dict(os.environ, OMP_NUM_THREADS="1", **(env or {}))
    full.setdefault("OMPI_MCA_btl_vader_single_copy_mechanism", "none")
    return subprocess.Popen(
        cmd,
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        env=full,
        start_new_session=True,
    )


def _wait_for_field_write(proc, xdmf, writes=2, timeout=240.0):
    """Block until ``writes`` steps are in history.csv and their fields in the XDMF file (the run is
    then mid-way: with output.xdmf_every = 1 every step writes its fields)."""
    history = xdmf.parent / "history.csv"
    t0 = time.monotonic()
    while time.monotonic() - t0 < timeout:
        if proc.poll() is not None:
            out, err = proc.communicate()
            pytest.fail(f"the run ended before it was interrupted:\n{out[-2000:]}\n{err[-2000:]}")
        rows = len(history.read_text().splitlines()) - 1 if history.exists() else 0
        if rows >= writes + 1 and xdmf.exists():
            return
        time.sleep(0.2)
    proc.kill()
    pytest.fail("no field write within the timeout")


def _finish(proc, timeout=120.0):
    try:
        out, err = proc.communicate(timeout=timeout)
    except subprocess.TimeoutExpired:
        os.killpg(proc.pid, signal.SIGKILL)
        out, err = proc.communicate()
        pytest.fail(
            f"the run did not end within {timeout:g} s of the signal (a hang):\n{err[-3000:]}"
        )
    return proc.returncode, out, err


def _read_back(outdir):
    """The mesh through dolfinx's reader, and every field write the XDMF lists through h5py, from
    the HDF5 file it names (``biaxial.h5`` once merged, a write's own file in ``.fields/`` when
    the run was killed first); (cells, writes per field)."""
    import xml.etree.ElementTree as ET

    import h5py
    from mpi4py import MPI
    from dolfinx import io

    with io.XDMFFile(MPI.COMM_SELF, str(outdir / "biaxial.xdmf"), "r") as xdmf:
        mesh = xdmf.read_mesh(name="mesh")
    fields: dict = {}
    for series in ET.parse(outdir / "biaxial.xdmf").getroot().find("Domain").findall("Grid"):
        if series.get("GridType") != "Collection":
            continue
        for grid in series.findall("Grid"):
            name, path = grid.find("Attribute/DataItem").text.strip().split(":", 1)
            with h5py.File(outdir / name, "r") as h5:
                data = h5[path][()]
            assert data.size and (abs(data) < 1e300).all()   # every write holds finite numbers
            fields[series.get("Name")] = fields.get(series.get("Name"), 0) + 1
    return mesh.topology.index_map(mesh.topology.dim).size_local, fields


def _stopped_in_order(cmd, out, sig):
    """Start the run, signal it mid-way, and check the orderly stop: exit code 128 + sig, a
    summary that says so, steps done; returns the summary."""
    proc = _start(cmd)
    _wait_for_field_write(proc, out / "biaxial.xdmf")
    proc.send_signal(sig)
    code, _, err = _finish(proc)
    assert code == 128 + sig, err[-2000:]
    s = _summary(out)
    assert s["converged"] is False and s["stop_reason"] == f"interrupted by {sig.name}"
    assert s["steps"] > 0
    return s


def _summary(outdir):
    assert not (outdir / "summary.json.tmp").exists()
    return json.loads((outdir / "summary.json").read_text())


@pytest.mark.parametrize("sig", [signal.SIGTERM, signal.SIGINT], ids=["SIGTERM", "SIGINT"])
def test_signal_serial_ends_cleanly(tmp_path, python_exe, sig):
    """A scheduler's SIGTERM, or Ctrl-C (SIGINT), after the mesh was built: the run stops in
    order (gmsh ≥ 4.11 used to reset SIGINT to its default action when it meshed, so Ctrl-C
    killed the process with no summary)."""
    out = tmp_path / "t"
    s = _stopped_in_order([python_exe, "-m", "fenicsgran", *LONG_RUN, "-o", str(out)], out, sig)
    assert 0 < s["final_time"]
    cells, fields = _read_back(out)
    assert cells == s["mesh"]["cells"]
    assert fields["displacement"] >= 2 and "stress_xx" in fields   # 2D: by components


def test_sigkill_keeps_the_fields_written(tmp_path, python_exe):
    out = tmp_path / "k"
    proc = _start([python_exe, "-m", "fenicsgran", *LONG_RUN, "-o", str(out)])
    _wait_for_field_write(proc, out / "biaxial.xdmf", writes=3)
    proc.send_signal(signal.SIGKILL)
    _finish(proc)
    _, fields = _read_back(out)
    assert fields["displacement"] >= 3


KILLED_MID_WRITE = """
import os, signal, sys
from mpi4py import MPI
import dolfinx.io
from fenicsgran import registry
from fenicsgran.config import load_config
from fenicsgran.output import RunWriter
from fenicsgran.simulation import Simulation

cfg = load_config("biaxial", overrides=["mesh.size=0.1"])
sim = Simulation(cfg, registry.build_problem(cfg, MPI.COMM_WORLD), MPI.COMM_WORLD)
writer = RunWriter(sys.argv[1], "biaxial", MPI.COMM_WORLD)
method = sys.argv[2]   # write_mesh: killed in the first write's set-up; write_function: the third
original = getattr(dolfinx.io.XDMFFile, method)

def killed_after_it(self, *args):
    original(self, *args)
    os.kill(os.getpid(), signal.SIGKILL)   # the HDF5 file is open, half written

if method == "write_function":
    writer.write_fields(sim, 0.0)
    writer.write_fields(sim, 1.0)
setattr(dolfinx.io.XDMFFile, method, killed_after_it)
writer.write_fields(sim, 2.0)
"""


def _killed_in(method, out, python_exe):
    proc = subprocess.run([python_exe, "-c", KILLED_MID_WRITE, str(out), method],
                          capture_output=True, text=True,
                          env=dict(os.environ, OMP_NUM_THREADS="1"), timeout=300)
    assert proc.returncode == -signal.SIGKILL, proc.stderr[-2000:]


def test_a_kill_while_the_mesh_is_written_leaves_no_xdmf(tmp_path, python_exe):
    """SIGKILL inside the first write's mesh write: no ``biaxial.xdmf`` names the open HDF5 file
    (the mesh pair is written in ``.fields/`` and moved out once closed)."""
    out = tmp_path / "m"
    _killed_in("write_mesh", out, python_exe)
    assert (out / ".fields" / "biaxial.mesh.h5").exists()
    assert not (out / "biaxial.xdmf").exists()


def test_a_kill_in_the_middle_of_a_field_write_keeps_the_earlier_writes(tmp_path, python_exe):
    """SIGKILL while a write's HDF5 file is open: the XDMF lists the two completed writes, whose
    data are intact, and nothing of the third (each write has a file of its own)."""
    out = tmp_path / "w"
    _killed_in("write_function", out, python_exe)
    assert (out / ".fields" / "biaxial.00002.h5").exists()   # the write that was killed
    _, fields = _read_back(out)
    assert set(fields.values()) == {2}, fields
    assert "biaxial.00002" not in (out / "biaxial.xdmf").read_text()


def _open_mpi_major(mpirun_cmd) -> int:
    """Open MPI's major version of the mpirun in use (0 for another MPI)."""
    out = subprocess.run([mpirun_cmd[0], "--version"], capture_output=True, text=True).stdout
    first = out.splitlines()[0] if out else ""
    if "Open MPI" not in first:
        return 0
    return int(first.split()[-1].split(".")[0])


def test_ctrl_c_on_mpirun_ends_every_rank(tmp_path, python_exe, mpirun_cmd):
    """Ctrl-C on mpirun: every rank ends and the fields written stay readable.  Open MPI 4
    gives the ranks 1 s between its SIGTERM and its SIGKILL, enough for this small run's
    summary; Open MPI 5 gives 0.25 s, and the summary is not asserted there (README: send
    SIGUSR1 instead, next test)."""
    out = tmp_path / "m"
    proc = _start([*mpirun_cmd, "2", python_exe, "-m", "fenicsgran", *LONG_RUN, "-o", str(out)])
    _wait_for_field_write(proc, out / "biaxial.xdmf")
    proc.send_signal(signal.SIGINT)
    code, _, err = _finish(proc)
    assert code != 0
    _, fields = _read_back(out)
    assert fields["displacement"] >= 2
    if _open_mpi_major(mpirun_cmd) >= 5:
        return
    s = _summary(out)
    assert s["converged"] is False and s["stop_reason"].startswith("interrupted by SIG"), s[
        "stop_reason"
    ]
    assert s["mpi_ranks"] == 2
    _, fields = _read_back(out)
    assert fields["displacement"] >= 2


@pytest.mark.parametrize("sig", [signal.SIGUSR1, signal.SIGUSR2], ids=["SIGUSR1", "SIGUSR2"])
def test_sigusr_on_mpirun_stops_every_rank_in_order(tmp_path, python_exe, mpirun_cmd, sig):
    """SIGUSR1/2 to mpirun reach every rank with no SIGKILL behind them: the run stops in order
    and writes its summary, whatever the Open MPI version."""
    out = tmp_path / "u"
    s = _stopped_in_order(
        [*mpirun_cmd, "2", python_exe, "-m", "fenicsgran", *LONG_RUN, "-o", str(out)], out, sig)
    assert s["mpi_ranks"] == 2
    _, fields = _read_back(out)
    assert fields["displacement"] >= 2


def test_sigint_to_one_rank_stops_all(tmp_path, python_exe, mpirun_cmd):
    out = tmp_path / "r"
    marker = str(out)
    proc = _start([*mpirun_cmd, "2", python_exe, "-m", "fenicsgran", *LONG_RUN, "-o", marker])
    _wait_for_field_write(proc, out / "biaxial.xdmf")
    ranks = subprocess.run(
        ["pgrep", "-f", "--", f"-m fenicsgran run biaxial.*-o {marker}$"],
        capture_output=True,
        text=True,
    ).stdout.split()
    ranks = [int(p) for p in ranks if int(p) != proc.pid]
    assert len(ranks) == 2, ranks
    os.kill(min(ranks), signal.SIGINT)
    code, _, err = _finish(proc)
    assert code != 0
    s = _summary(out)
    assert s["stop_reason"] == "interrupted by SIGINT" and s["converged"] is False


def test_exit_code_of_a_normal_end_and_summary_keys(tmp_path, run_cli):
    s = run_cli.problem("biaxial", tmp_path / "n", "mesh.size=0.25", "loading.steps=4")
    assert s["converged"] is True and s["stop_reason"] == "end of the run reached"
    assert s["final_time"] == pytest.approx(30.0)


if sys.platform != "linux":  # pragma: no cover
    pytestmark = pytest.mark.skip("signals and /proc are Linux-specific here")


SIGINT_WHILE_MESHING = """
import os, signal, sys
import geometries.rectangle as rectangle
from fenicsgran import cli
build = rectangle.biaxial_specimen
def interrupted_build(model, **kw):
    os.kill(os.getpid(), signal.SIGINT)   # Ctrl-C while gmsh builds the mesh
    return build(model, **kw)
rectangle.biaxial_specimen = interrupted_build
sys.exit(cli.main(sys.argv[1:]))
"""


def test_ctrl_c_while_gmsh_meshes_stops_in_order(tmp_path, python_exe):
    """Debian 12's gmsh 4.8 resets SIGINT to its default action when its module is imported
    (after the run installed its handler): Ctrl-C during the mesh build killed the run at once,
    exit 130 and nothing written.  Now it stops in order before the first step."""
    out = tmp_path / "m"
    proc = _start([python_exe, "-c", SIGINT_WHILE_MESHING, "run", "biaxial", "--quiet",
                   "--set", "mesh.size=0.1", "-o", str(out)])
    code, _, err = _finish(proc)
    assert code == 128 + signal.SIGINT, err[-2000:]
    s = _summary(out)
    assert s["stop_reason"] == "interrupted by SIGINT" and s["steps"] == 0


KILLED_IN_RESULTS = """
import os, signal, sys
from fenicsgran import cli, interrupt
from fenicsgran.problems.biaxial import Biaxial
install = interrupt.install
def install_with_a_pending_sigterm():
    install()
    interrupt._received.append(signal.SIGTERM)   # a scheduler's SIGTERM during the set-up
interrupt.install = install_with_a_pending_sigterm
Biaxial.results = lambda self, sim: os._exit(137)   # then its SIGKILL, while results are made
sys.exit(cli.main(sys.argv[1:]))
"""


def test_a_kill_while_the_results_are_computed_leaves_the_summary_of_the_stop(tmp_path,
                                                                              python_exe):
    """Open MPI 4's mpirun sends SIGKILL 1 s after its SIGTERM, and a scheduler does the same
    after its grace time: a run killed while it computed its results left no summary.json
    (under load, test_ctrl_c_on_mpirun_ends_every_rank failed so).  The summary of the stop
    is now written first."""
    out = tmp_path / "k"
    proc = _start([python_exe, "-c", KILLED_IN_RESULTS, "run", "biaxial", "--quiet",
                   "--set", "mesh.size=0.25", "-o", str(out)])
    code, _, err = _finish(proc)
    assert code == 137, err[-2000:]
    s = _summary(out)
    assert s["stop_reason"] == "interrupted by SIGTERM" and s["signal"] == signal.SIGTERM
    assert s["results"] == {} and "still being computed" in s["results_note"]
