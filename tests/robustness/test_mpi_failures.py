"""MPI: a failure on one rank ends the whole job within seconds, with one message."""

from __future__ import annotations

import os

import pytest

pytestmark = pytest.mark.mpi

TIMEOUT = 120  # s: a hang fails the test (run_cli kills the process group)


def _run(run_cli, args):
    return run_cli(args, nprocs=2, timeout=TIMEOUT)


def test_output_under_a_file_exits_2_on_all_ranks(run_cli, tmp_path):
    (tmp_path / "afile").write_text("x")
    proc = _run(
        run_cli, ["run", "biaxial", "--set", "mesh.size=0.1", "-o", str(tmp_path / "afile" / "out")]
    )
    assert proc.returncode == 2, proc.stderr[-2000:]
    assert proc.stderr.count("fenicsgran: error:") == 1, proc.stderr


def test_corrupt_mesh_file_ends_all_ranks(run_cli, tmp_path):
    bad = tmp_path / "bad.msh"
    bad.write_bytes(os.urandom(3000))
    proc = _run(run_cli, ["run", "biaxial", "--set", f"mesh.file={bad}", "-o", str(tmp_path / "o")])
    assert proc.returncode == 2, proc.stderr[-2000:]
    assert proc.stderr.count("mesh.file") == 1, proc.stderr


INJECT = """
import sys
from mpi4py import MPI
from fenicsgran import cli, simulation
step = simulation.Simulation.step
def failing_step(self, dt):
    if MPI.COMM_WORLD.rank == 1 and self.step_count == 3:
        raise RuntimeError("injected failure")
    return step(self, dt)
simulation.Simulation.step = failing_step
sys.exit(cli.main(sys.argv[1:]))
"""


def test_exception_on_one_rank_aborts_all(mpirun_cmd, python_exe, tmp_path):
    """Rank 1 raises in its 4th step while rank 0 goes on into the next collective: all end."""
    import subprocess

    cmd = [
        *mpirun_cmd,
        "2",
        python_exe,
        "-c",
        INJECT,
        "run",
        "biaxial",
        "--quiet",
        "--set",
        "mesh.size=0.25",
        "--set",
        "loading.steps=50",
        "-o",
        str(tmp_path / "o"),
    ]
    env = dict(os.environ, OMP_NUM_THREADS="1")
    env.setdefault("OMPI_MCA_btl_vader_single_copy_mechanism", "none")
    proc = subprocess.run(cmd, capture_output=True, text=True, timeout=TIMEOUT, env=env)
    assert proc.returncode != 0
    assert proc.stderr.count("error on rank 1 of 2: RuntimeError: injected failure") == 1, (
        proc.stderr[-3000:]
    )
    # rank 0, left waiting in a collective and killed by the abort, wrote nothing: the failing
    # rank writes the summary (there was none before)
    import json

    s = json.loads((tmp_path / "o" / "summary.json").read_text())
    assert s["converged"] is False and s["written_by_rank"] == 1 and s["steps"] == 3
    assert "injected failure" in s["error"] and s["timings"]["run_s"] > 0
    assert not list((tmp_path / "o").glob("summary.json.tmp*"))
