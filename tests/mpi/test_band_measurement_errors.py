"""A band measurement refused on one rank is refused on every rank: no rank waits alone in a
collective (a NaN plastic strain at one rank's point used to raise there only, and the other
rank hung in the scan's reduction)."""
import os
import subprocess

import pytest

SCRIPT = """
import numpy as np
from mpi4py import MPI
from fenicsgran import localization

comm = MPI.COMM_WORLD
rng = np.random.default_rng(comm.rank)
x = rng.random((200, 2))
w = np.ones(200)
if comm.rank == 0:
    w[7] = np.nan
try:
    localization.measure_band(x, w, bin_width=0.05, comm=comm)
    line = f"rank {comm.rank}: measured"
except ValueError as err:
    line = f"rank {comm.rank}: refused: {err}"
lines = comm.gather(line, root=0)
if comm.rank == 0:
    print("\\n".join(lines), flush=True)
"""


@pytest.mark.mpi
def test_bad_weights_on_one_rank_are_refused_on_both(mpirun_cmd, python_exe, tmp_path):
    script = tmp_path / "weights.py"
    script.write_text(SCRIPT)
    env = {**os.environ, "OMP_NUM_THREADS": "1"}
    env.setdefault("OMPI_MCA_btl_vader_single_copy_mechanism", "none")   # as run_cli
    proc = subprocess.run([*mpirun_cmd, "2", python_exe, str(script)], capture_output=True,
                          text=True, timeout=120, env=env)
    assert proc.returncode == 0, f"rc {proc.returncode}: {proc.stdout!r} {proc.stderr!r}"
    assert proc.stdout.split("\n")[:2] == [
        "rank 0: refused: measure_band: weights must be finite and nonnegative",
        "rank 1: refused: measure_band: weights must be finite and nonnegative"], proc.stdout
