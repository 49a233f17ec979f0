"""bench/solver_tables.py: repeated runs are paired by repeat, and the targets use medians."""

import json
import os
import sys

import pytest

sys.path.insert(0, os.path.join(os.path.dirname(__file__), "..", "..", "bench"))
solver_tables = pytest.importorskip("solver_tables")


def _run(dofs, ranks, t_per_newton, **extra):
    """A run record with the keys the table reads (s per Newton iteration ``t_per_newton``)."""
    run = {"problem": "cylinder", "dofs": dofs, "ranks": ranks, "linear_solver": "elastic_amg",
           "converged": True, "newton_per_plastic_step": 1.75, "max_newton": 2,
           "krylov_per_newton": 14.0, "t_per_newton": t_per_newton, "t_elastic": 10.0,
           "ratio": t_per_newton / 10.0, "peak_axial_stress": 231.7e3,
           "busy_cores_before": 0.0}
    run.update(extra)
    return run


def test_run_files_carry_the_repeat(tmp_path):
    first = solver_tables.run_file(str(tmp_path), "cylinder", 0.046, 2, "elastic_amg")
    third = solver_tables.run_file(str(tmp_path), "cylinder", 0.046, 2, "elastic_amg", 2)
    assert os.path.basename(first) == "cylinder_h0.046_np2_elastic_amg.json"
    assert os.path.basename(third) == "cylinder_h0.046_np2_elastic_amg_r2.json"
    assert solver_tables.repeat_of(first) == 0 and solver_tables.repeat_of(third) == 2
    for path, t in ((first, 3.0), (third, 4.0)):
        with open(path, "w") as fh:
            json.dump(_run(338_793, 2, t), fh)
    runs = solver_tables.load(str(tmp_path))["cylinder"]
    assert sorted((r["repeat"], r["t_per_newton"]) for r in runs) == [(0, 3.0), (2, 4.0)]


def test_speedup_pairs_each_two_rank_run_with_the_one_rank_run_of_its_repeat():
    # repeat 0: 6.0 / 3.0 = 2.0; repeat 1: 5.0 / 4.0 = 1.25; repeat 2: 5.5 / 3.5 = 1.571...
    runs = [_run(338_793, 1, 6.0, repeat=0), _run(338_793, 2, 3.0, repeat=0),
            _run(338_793, 1, 5.0, repeat=1), _run(338_793, 2, 4.0, repeat=1),
            _run(338_793, 1, 5.5, repeat=2), _run(338_793, 2, 3.5, repeat=2)]
    text = solver_tables.table(runs)
    line = [ln for ln in text.splitlines() if ln.startswith("- 2-rank speed-up")]
    assert len(line) == 1
    assert "1.57 (median of 3 pairs, 1.25–2.00)" in line[0]
    rows = [ln for ln in text.splitlines() if ln.startswith("| 338,793 | 2 |")]
    assert [row.split("|")[12].strip() for row in rows] == ["2.00", "1.25", "1.57"]


def test_cost_per_dof_uses_the_median_run_of_each_size():
    # size A: 1-rank runs 1.0, 9.0, 2.0 s -> median 2.0 s (2e-5 s/dof); size B: 4.0 s (2e-5)
    runs = [_run(100_000, 1, t, repeat=k) for k, t in enumerate((1.0, 9.0, 2.0))]
    runs.append(_run(200_000, 1, 4.0))
    text = solver_tables.table(runs)
    assert "cost per dof within ±0 % of the mean" in text
    assert solver_tables.median_run([_run(1, 1, t) for t in (3.0, 1.0, 2.0, 4.0)])[
        "t_per_newton"] == 2.0


def test_a_failed_run_fails_the_tables_and_leaves_no_old_numbers(tmp_path, monkeypatch, capsys):
    """A run that fails (here: mpirun replaced by ``false``) made the command exit 0 with the
    previous run's file still in the table; now its old file is removed and the exit is 1."""
    old = solver_tables.run_file(str(tmp_path), "biaxial", 0.04, 1, "mumps")
    kept = solver_tables.run_file(str(tmp_path), "cylinder", 0.13, 1, "mumps")
    for path in (old, kept):
        with open(path, "w") as fh:
            json.dump(_run(20_000, 1, 1.0), fh)
    monkeypatch.setattr(solver_tables, "_mpirun_prefix", lambda: ["false"])
    code = solver_tables.main(["--series", "quick", "--solvers", "mumps", "--ranks", "1",
                               "--outdir", str(tmp_path), "--wait-idle", "0"])
    assert code == 1
    assert not os.path.exists(old)      # the failed run's earlier numbers are gone
    assert os.path.exists(kept)         # a run the series did not ask for is kept
    assert "2 run(s) failed" in capsys.readouterr().out
