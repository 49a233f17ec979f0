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
    assert cli.main(["run", "biaxial", "-o", str(out), "--quiet", *FAST]) == 2
    err = capsys.readouterr().err
    assert "--overwrite" in err and len(err.strip().splitlines()) == 1
    assert cli.main(["run", "biaxial", "-o", str(out), "--quiet", "--overwrite", *FAST]) == 0
    names = {p.name for p in out.iterdir()}
    assert "other.xdmf" not in names and "notes.txt" in names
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


def test_manifest_lists_what_the_run_wrote(tmp_path):
    out = tmp_path / "o"
    assert cli.main(["run", "biaxial", "-o", str(out), "--quiet", *FAST]) == 0
    listed = set((out / ".fenicsgran-run").read_text().split())
    on_disk = {p.name for p in out.iterdir() if p.is_file() and not p.name.startswith(".")}
    assert listed == on_disk
