"""Every demo runs in its short mode, serially and on 2 ranks, and gives the same answer."""
import json
import subprocess
import sys
from pathlib import Path

import pytest

DEMOS = sorted((Path(__file__).resolve().parent.parent / "demos").glob("*.py"))


@pytest.mark.mpi
@pytest.mark.parametrize("demo", DEMOS, ids=[d.stem for d in DEMOS])
def test_demo_runs_serial_and_on_two_ranks(demo, mpirun_cmd, tmp_path):
    summaries = {}
    for n in (1, 2):
        out = tmp_path / f"np{n}"
        cmd = [sys.executable, "-m", "mpi4py", str(demo), "--short", "-o", str(out)]
        if n > 1:
            cmd = mpirun_cmd + [str(n)] + cmd
        proc = subprocess.run(cmd, capture_output=True, text=True, timeout=600,
                              env={**__import__("os").environ, "OMP_NUM_THREADS": "1"})
        assert proc.returncode == 0, proc.stdout[-3000:] + proc.stderr[-3000:]
        summaries[n] = json.loads((out / "summary.json").read_text())
        assert summaries[n]["converged"]
    s, p = summaries[1]["results"], summaries[2]["results"]
    scalars = [k for k, v in s.items() if isinstance(v, float) and not k.endswith("_deg")]
    assert scalars
    for key in scalars:   # the physical observables; angles from the band scan within 0.5°
        assert p[key] == pytest.approx(s[key], rel=1e-6, abs=1e-12), key
    for key in (k for k, v in s.items() if isinstance(v, float) and k.endswith("_deg")):
        assert abs(p[key] - s[key]) <= 0.5, key
