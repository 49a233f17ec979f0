"""Every demo runs in its short mode on 2 ranks, as the README runs it, and converges.

That 2 ranks give the serial answer is checked problem by problem (the ``two_ranks`` tests of
tests/verification and tests/mpi), on the same code paths the demos drive.
"""
import json
import math
import os
import subprocess
import sys
from pathlib import Path

import pytest

DEMOS = sorted((Path(__file__).resolve().parent.parent / "demos").glob("*.py"))


@pytest.mark.mpi
@pytest.mark.parametrize("demo", DEMOS, ids=[d.stem for d in DEMOS])
def test_demo_runs_on_two_ranks(demo, mpirun_cmd, tmp_path):
    cmd = mpirun_cmd + ["2", sys.executable, "-m", "mpi4py", str(demo), "--short", "-o",
                        str(tmp_path)]
    proc = subprocess.run(cmd, capture_output=True, text=True, timeout=600,
                          env={**os.environ, "OMP_NUM_THREADS": "1"})
    assert proc.returncode == 0, proc.stdout[-3000:] + proc.stderr[-3000:]
    summary = json.loads((tmp_path / "summary.json").read_text())
    assert summary["converged"] and summary["mpi_ranks"] == 2
    scalars = [v for v in summary["results"].values() if isinstance(v, float)]
    assert scalars and all(math.isfinite(v) for v in scalars)
    assert list(tmp_path.glob("*.png")), "the demo wrote no plot"
