"""A reused output directory never mixes runs; summary.json is always complete."""

from __future__ import annotations

import errno
import json


from fenicsgran import cli

FAST = ["--set", "mesh.size=0.25", "--set", "loading.steps=4"]


def test_second_run_clears_the_files_of_the_first(tmp_path):
    out = tmp_path / "o"
    assert cli.main(["run", "biaxial", "-o", str(out), "--quiet", *FAST]) == 0
    assert (out / "band_scan.png").exists() or (out / "stress_strain.png").exists()
    # another problem into the same directory: the biaxial files go, the new ones stay
    assert (
        cli.main(
            [
                "run",
                "inclined_plane",
                "-o",
                str(out),
                "--quiet",
                "--set",
                "loading.duration=0.2",
                "--set",
                "loading.steps=4",
                "--set",
                "loading.snapshots=2",
                "--set",
                "mesh.cells=8",
            ]
        )
        == 0
    )
    names = {p.name for p in out.iterdir()}
    assert (
        "biaxial.xdmf" not in names
        and "biaxial.h5" not in names
        and "stress_strain.png" not in names
    )
    assert {"inclined_plane.xdmf", "summary.json", "history.csv"} <= names
    assert json.loads((out / "summary.json").read_text())["problem"] == "inclined_plane"


def test_a_run_that_fails_early_leaves_no_old_summary(tmp_path, capsys):
    out = tmp_path / "o"
    assert cli.main(["run", "biaxial", "-o", str(out), "--quiet", *FAST]) == 0
    # a run that stops at its first step (Newton limited to 0 iterations cannot converge)
    code = cli.main(
        [
            "run",
            "biaxial",
            "-o",
            str(out),
            "--quiet",
            *FAST,
            "--set",
            "solver.snes_max_it=1",
            "--set",
            "solver.min_dt_fraction=0.9",
            "--set",
            "loading.axial_strain=0.2",
        ]
    )
    assert code == 1
    s = json.loads((out / "summary.json").read_text())
    assert s["converged"] is False and s["config"]["solver"]["snes_max_it"] == 1
    rows = (
        (out / "history.csv").read_text().splitlines()
        if (out / "history.csv").exists()
        else ["header"]
    )
    assert len(rows) - 1 == s["steps"]


def test_foreign_results_are_refused_without_overwrite(tmp_path, capsys):
    out = tmp_path / "o"
    out.mkdir()
    (out / "summary.json").write_text("{}")
    (out / "other.xdmf").write_text("<Xdmf/>")
    (out / "notes.txt").write_text("mine")
    (out / "my_photo.png").write_bytes(b"mine too")   # --overwrite removed every PNG before
    assert cli.main(["run", "biaxial", "-o", str(out), "--quiet", *FAST]) == 2
    err = capsys.readouterr().err
    assert "--overwrite" in err and len(err.strip().splitlines()) == 1
    assert cli.main(["run", "biaxial", "-o", str(out), "--quiet", "--overwrite", *FAST]) == 0
    names = {p.name for p in out.iterdir()}
    assert "other.xdmf" not in names and {"notes.txt", "my_photo.png"} <= names
    assert json.loads((out / "summary.json").read_text())["problem"] == "biaxial"


def test_summary_write_failure_keeps_the_previous_file(tmp_path, monkeypatch):
    from mpi4py import MPI
    from fenicsgran import output

    writer = output.RunWriter(str(tmp_path), "biaxial", MPI.COMM_WORLD)
    assert writer.write_summary({"run": 1})
    real_open = open

    def full_disk(path, mode="r", *args, **kwargs):
        if str(path).endswith(".tmp") and "w" in mode:
            fh = real_open(path, mode, *args, **kwargs)
            fh.close()
            raise OSError(errno.ENOSPC, "No space left on device")
        return real_open(path, mode, *args, **kwargs)

    monkeypatch.setattr("builtins.open", full_disk)
    assert writer.write_summary({"run": 2}) is False
    monkeypatch.undo()
    assert json.loads((tmp_path / "summary.json").read_text()) == {"run": 1}
    assert not (tmp_path / "summary.json.tmp").exists()


def test_two_field_writes_at_one_time_are_kept_apart_not_merged(tmp_path, caplog):
    """Two writes at the same t: the merge refuses them (a warning), and the XDMF keeps naming
    each write's own file, so neither is lost; distinct times merge into biaxial.h5."""
    import h5py
    from mpi4py import MPI

    from fenicsgran import output, registry
    from fenicsgran.config import load_config
    from fenicsgran.simulation import Simulation

    cfg = load_config("biaxial", overrides=["mesh.size=0.1"])
    sim = Simulation(cfg, registry.build_problem(cfg, MPI.COMM_WORLD), MPI.COMM_WORLD)
    for name, times in (("same", (1.0, 1.0)), ("distinct", (1.0, 2.0))):
        writer = output.RunWriter(str(tmp_path / name), "biaxial", MPI.COMM_WORLD)
        for t in times:
            writer.write_fields(sim, t)
        writer.close()
    assert "two field writes hold /Function/" in caplog.text
    same = (tmp_path / "same" / "biaxial.xdmf").read_text()
    assert ".fields/biaxial.00000.h5:/Function/displacement/1" in same
    assert ".fields/biaxial.00001.h5:/Function/displacement/1" in same
    assert not (tmp_path / "same" / "biaxial.h5.tmp").exists()
    distinct = tmp_path / "distinct"
    assert ".fields" not in (distinct / "biaxial.xdmf").read_text()
    assert not (distinct / ".fields").exists()
    with h5py.File(distinct / "biaxial.h5", "r") as h5:
        assert sorted(h5["Function/displacement"]) == ["1", "2"]
        assert "geometry" in h5["Mesh/mesh"]


def test_manifest_lists_what_the_run_wrote(tmp_path):
    out = tmp_path / "o"
    assert cli.main(["run", "biaxial", "-o", str(out), "--quiet", *FAST]) == 0
    listed = set((out / ".fenicsgran-run").read_text().split())
    on_disk = {p.name for p in out.iterdir() if p.is_file() and not p.name.startswith(".")}
    assert listed == on_disk


def test_summary_says_where_the_time_went(tmp_path):
    """``timings``: the phases lie inside the wall time, the assemblies inside the Newton
    solves."""
    out = tmp_path / "o"
    assert cli.main(["run", "biaxial", "-o", str(out), "--quiet", *FAST,
                     "--set", "output.xdmf_every=1"]) == 0
    summary = json.loads((out / "summary.json").read_text())
    t = summary["timings"]
    assert all(v >= 0.0 for v in t.values()), t
    assert t["setup_s"] + t["run_s"] + t["results_s"] <= summary["wall_time_s"], t
    in_loop = t["newton_solves_s"] + t["state_commit_s"] + t["observables_s"] + t["field_output_s"]
    assert in_loop <= t["run_s"], t
    assert t["residual_assembly_s"] + t["jacobian_assembly_s"] <= t["newton_solves_s"], t
    assert t["field_output_s"] > 0.0 and t["newton_solves_s"] > 0.0, t


def test_timings_count_only_what_ran_since_the_start_of_the_run():
    """The timer totals run on over a process's runs: a run reports the difference."""
    import time

    from mpi4py import MPI

    from fenicsgran import run, timers

    with timers.region("fenicsgran: observe"):   # an earlier run's observables
        time.sleep(0.5)
    before = run._timer_totals()
    with timers.region("fenicsgran: observe"):
        time.sleep(0.05)
    t = run.phase_timings(MPI.COMM_WORLD, before, setup_s=1.0, run_s=2.0, results_s=3.0)
    assert 0.05 <= t["observables_s"] < 0.5
    assert (t["setup_s"], t["run_s"], t["results_s"]) == (1.0, 2.0, 3.0)


def test_summary_values_are_strict_json_also_as_numpy_types():
    """NaN and ±inf become null wherever they sit: as Python floats, as numpy scalars and inside
    numpy arrays (a results key computed on a point set that turned out empty)."""
    import numpy as np

    from fenicsgran.output import _jsonable

    raw = {"a": float("nan"), "b": np.float64("inf"), "c": np.array([np.nan, 1.5]),
           "d": [np.float32(-np.inf), np.int64(3)], "e": {"f": np.array([[np.nan]])},
           "g": np.bool_(True)}
    text = json.dumps(_jsonable(raw), allow_nan=False)
    assert json.loads(text) == {"a": None, "b": None, "c": [None, 1.5], "d": [None, 3],
                                "e": {"f": [[None]]}, "g": True}


def test_a_signal_before_the_first_step_with_no_field_output_ends_cleanly(tmp_path, monkeypatch):
    """``output.xdmf_every = 0`` writes the fields at the start and at the end.  A SIGTERM pending
    from the start stops the first step; the end has then nothing new to write (writing t = 0
    twice was an HDF5 error, a traceback instead of exit 143)."""
    import signal

    from fenicsgran import interrupt

    install = interrupt.install
    monkeypatch.setattr(interrupt, "_received", [])   # this test's own signal record

    def install_with_a_pending_sigterm():
        install()
        interrupt._received.append(signal.SIGTERM)

    monkeypatch.setattr(interrupt, "install", install_with_a_pending_sigterm)
    code = cli.main(["run", "biaxial", "-o", str(tmp_path), "--quiet", "--set", "mesh.size=0.25",
                     "--set", "loading.steps=4", "--set", "output.xdmf_every=0"])
    assert code == 128 + signal.SIGTERM
    s = json.loads((tmp_path / "summary.json").read_text())
    assert s["steps"] == 0 and s["signal"] == signal.SIGTERM, s["stop_reason"]
    assert "SIGTERM" in s["stop_reason"]
    import re

    times = re.findall(r'<Time Value="([^"]*)"', (tmp_path / "biaxial.xdmf").read_text())
    assert set(times) == {"0"} and len(times) == len(set(re.findall(
        r'<Attribute Name="([^"]*)"', (tmp_path / "biaxial.xdmf").read_text())))   # t = 0, once
