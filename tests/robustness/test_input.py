"""No input is silently ignored or misread: each case is a clean one-line error (exit 2) or does
what it says; unused PETSc options are reported; the output directory is checked first."""

from __future__ import annotations

import json
import math
import os

import pytest

from fenicsgran import cli
from fenicsgran.config import load_config
from fenicsgran.materials.nikolaevskii import dilatancy_rate, dissipative_friction_bound
from fenicsgran.schema import ConfigError

FAST = ["--set", "mesh.size=0.25", "--set", "loading.steps=4"]


def _one_line_error(capsys, args, key):
    assert cli.main(args) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1, err
    assert key in err, err
    return err


VARIANT_KEYS = {
    "phi_deg with hardening": (["material.phi_deg=35"], "material.phi_deg"),
    "softening with hardening": (["material.softening=1e6"], "material.softening"),
    "cone_match with hardening": (
        ["material.cone_match=triaxial_compression"],
        "material.cone_match",
    ),
    "alpha0 with constant_angles": (
        ["material.variant=constant_angles", "material.alpha0=0.9"],
        "material.alpha0",
    ),
    "ep_star with constant_angles": (
        ["material.variant=constant_angles", "material.ep_star=0.02"],
        "material.ep_star",
    ),
}


@pytest.mark.parametrize("case", VARIANT_KEYS)
def test_key_of_another_variant_is_refused(case, tmp_path, capsys):
    overrides, key = VARIANT_KEYS[case]
    args = ["run", "biaxial", "-o", str(tmp_path / "o")]
    for o in overrides:
        args += ["--set", o]
    err = _one_line_error(capsys, args, key)
    assert "material.variant" in err
    assert not (tmp_path / "o").exists()


UNREAD_KEYS = {
    # (problem, overrides, the unread key, the key it depends on); each ran unchanged before
    "wall friction of a smooth hopper wall": (
        "hopper", ["loading.wall_friction_deg=55"], "loading.wall_friction_deg", "loading.wall"),
    "penalty of a rough flow wall": (
        "hopper_flow", ["loading.wall_penalty=1"], "loading.wall_penalty", "loading.wall"),
    "wall slip of a rough flow wall": (
        "hopper_flow", ["loading.wall_slip_regularization=100"],
        "loading.wall_slip_regularization", "loading.wall"),
    "non-local wall of the local law": (
        "hopper_flow", ["loading.nonlocal_wall=local"], "loading.nonlocal_wall",
        "loading.nonlocal_length"),
    "noise seed without noise": (
        "biaxial", ["mesh.strength_noise_seed=3"], "mesh.strength_noise_seed",
        "mesh.strength_noise"),
    "lateral zone's elevation of the axis zone": (
        "cylinder", ["mesh.weak_zone_at=axis_bottom", "mesh.weak_zone_elevation=0.5"],
        "mesh.weak_zone_elevation", "mesh.weak_zone_at"),
    "AMG of a direct solve": (
        "biaxial", ["solver.linear_solver=mumps", "solver.elastic_amg=hypre"],
        "solver.elastic_amg", "solver.linear_solver"),
    "auto's limit beside a chosen solver": (
        "biaxial", ["solver.linear_solver=elastic_amg", "solver.auto_direct_max_dofs=5"],
        "solver.auto_direct_max_dofs", "solver.linear_solver"),
    "column's max_duration without until_steady": (
        "inclined_plane", ["loading.max_duration=1e9"], "loading.max_duration",
        "loading.until_steady"),
}


@pytest.mark.parametrize("case", UNREAD_KEYS)
def test_a_key_the_run_would_not_read_is_refused(case, tmp_path, capsys):
    """A key read only for another wall, solver, zone or mode is refused with the key it
    depends on (a smooth hopper wall with ``wall_friction_deg = 55`` wrote a byte-identical
    history before)."""
    problem, overrides, key, depends = UNREAD_KEYS[case]
    args = ["run", problem, "-o", str(tmp_path / "o")]
    for o in overrides:
        args += ["--set", o]
    err = _one_line_error(capsys, args, key)
    assert f"read only when {depends}" in err
    assert not (tmp_path / "o").exists()


def test_a_column_longer_than_the_unread_max_duration_runs():
    """``max_duration`` bounds only a run until steady: a 300 s run without it is accepted
    (it was refused for max_duration = 200 s below the duration)."""
    from fenicsgran.config import load_config

    assert load_config("inclined_plane", overrides=["loading.duration=300"]).loading.duration == 300
    with pytest.raises(ConfigError, match="max_duration"):
        load_config("inclined_plane", overrides=["loading.duration=300",
                                                 "loading.until_steady=true"])
    # a run until steady of 1e11 nominal steps is refused before the mesh (it was after)
    with pytest.raises(ConfigError, match=r"max_duration = 1000000000.0 is 1e\+11 nominal steps"):
        load_config("shear_layer", overrides=["loading.until_steady=true",
                                              "loading.max_duration=1e9"])


HUGE = "1" + "0" * 400


@pytest.mark.parametrize("key", ["solver.snes_rtol", "loading.steps", "output.xdmf_every"])
def test_an_integer_too_large_for_a_float_is_a_one_line_error(key, tmp_path, capsys):
    """A 401-digit integer raised OverflowError (a traceback, exit code 1) in the float
    conversion or the finiteness check."""
    _one_line_error(capsys, ["run", "biaxial", "-o", str(tmp_path / "o"), "--set",
                             f"{key}={HUGE}"], key)


def test_a_hopper_discharge_of_a_billion_steps_is_refused(tmp_path, capsys):
    """discharge_max_time/discharge_dt = 1e9 ran (4,100 steps in 30 s, about 90 days) with no
    warning: the filling's step was the only one checked."""
    _one_line_error(capsys, ["run", "hopper", "-o", str(tmp_path / "o"), "--set",
                             "loading.discharge_dt=1e-9"], "loading.discharge_dt")


def test_alpha_star_beside_phi0_is_refused(tmp_path, capsys):
    """α* comes from φ0 when phi0_deg > 0 (α* = sin 2φ0): an alpha_star given beside it that
    disagrees would go unused, so the pair is refused (one that agrees, as the calibration
    writes it, is accepted: test_calibrate_command_writes_a_usable_config)."""
    args = ["run", "biaxial", "-o", str(tmp_path / "o"),
            "--set", "material.phi0_deg=20", "--set", "material.alpha_star=0.6"]
    err = _one_line_error(capsys, args, "material.alpha_star")
    assert "material.phi0_deg" in err
    assert not (tmp_path / "o").exists()


@pytest.mark.parametrize("phi0_deg,accepted", [(20.0, False), (23.0273, False), (23.02724, True)])
def test_alpha_star_at_its_default_beside_phi0_is_checked_too(phi0_deg, accepted):
    """An alpha_star given at its default value (0.72) beside a phi0_deg that sets another α*
    went unused without a word (the check had taken the default for "not given"); it is
    checked as any given value: sin 2φ0 = 0.72 at φ0 = 23.02724°, to 1e-6 (23.0273°: 2e-6 off)."""
    material = {"phi0_deg": phi0_deg, "alpha_star": 0.72, "alpha0": 0.8}
    overrides = [f"material.{k}={v!r}" for k, v in material.items()]
    if accepted:
        cfg = load_config("biaxial", overrides=overrides).material
        assert cfg.critical_friction == pytest.approx(0.72, rel=1e-6)
    else:
        with pytest.raises(ConfigError, match="material.alpha_star = 0.72 and material.phi0_deg"):
            load_config("biaxial", overrides=overrides)
    default_alpha_star = load_config("biaxial", overrides=[f"material.phi0_deg={phi0_deg!r}"])
    assert default_alpha_star.material.critical_friction == pytest.approx(
        math.sin(2 * math.radians(phi0_deg)), rel=1e-12)   # alpha_star not given: φ0 sets it


def test_a_hardening_friction_whose_dilatancy_exceeds_it_is_refused(tmp_path, capsys):
    """α* = 0.3 with α0 = 0.71 (the root bound of (4.3) is 0.712) gave Λ(α0) = 0.885 > α0: a
    negative plastic work (α − Λ)p, which ran without a word.  Refused above the crossing
    Λ(α) = α, which the bound's closed form gives; just below it the pair loads."""
    bound = dissipative_friction_bound(0.3)
    assert float(dilatancy_rate(bound, 0.3)) == pytest.approx(bound, rel=1e-12)
    assert bound == pytest.approx(0.678, abs=1e-3)
    args = ["run", "biaxial", "-o", str(tmp_path / "o"),
            "--set", "material.alpha_star=0.3", "--set", "material.alpha0=0.71"]
    err = _one_line_error(capsys, args, "material.alpha0")
    assert "plastic work" in err and f"{bound:.4g}" in err
    ok = load_config("biaxial", overrides=["material.alpha_star=0.3",
                                           f"material.alpha0={bound - 1e-3}"])
    assert ok.material.alpha0 == pytest.approx(bound - 1e-3)


NOT_FINITE = {
    "E = inf": ("material.E=inf", "material.E"),
    "viscosity = inf": ("material.viscosity=inf", "material.viscosity"),
    "confining pressure = inf": ("loading.confining_pressure=inf", "loading.confining_pressure"),
    "strain rate = inf": ("loading.axial_strain_rate=inf", "loading.axial_strain_rate"),
    "strain rate = nan": ("loading.axial_strain_rate=nan", "loading.axial_strain_rate"),
    "strain rate below resolution": (
        "loading.axial_strain_rate=1e-320",
        "loading.axial_strain_rate",
    ),
}


@pytest.mark.parametrize("case", NOT_FINITE)
def test_non_finite_or_unresolvable_values_are_refused(case, tmp_path, capsys):
    override, key = NOT_FINITE[case]
    _one_line_error(capsys, ["run", "biaxial", "-o", str(tmp_path / "o"), "--set", override], key)


def test_ranges_print_infinity_as_open():
    from fenicsgran.config import ConfigError, load_config

    with pytest.raises(ConfigError, match=r"\(0, inf\)"):
        load_config("biaxial", overrides=["material.E=-1"])


def test_attached_short_options_are_argparse_forms(tmp_path, monkeypatch):
    """-oDIR and -cFILE with underscores in the name are ours, not PETSc options."""
    cfg = tmp_path / "my_cfg.toml"
    cfg.write_text("[mesh]\nsize = 0.25\n[loading]\nsteps = 4\n[output]\nplots = false\n")
    monkeypatch.chdir(tmp_path)
    assert cli.main(["run", "biaxial", "-oresults/x_y", "-cmy_cfg.toml", "--quiet"]) == 0
    summary = json.loads((tmp_path / "results" / "x_y" / "summary.json").read_text())
    assert summary["config"]["mesh"]["size"] == 0.25 and summary["steps"] >= 4
    petsc, ours = cli.split_petsc_options(
        [
            "-oresults/x_y",
            "-options_left",
            "-fenicsgran_snes_rtol",
            "1e-8",
            "-cmy_cfg.toml",
            "-snes_monitor",
        ]
    )
    assert ours == ["-oresults/x_y", "-cmy_cfg.toml"]
    assert petsc == ["-options_left", "-fenicsgran_snes_rtol", "1e-8", "-snes_monitor"]


PETSC_TWINS = {
    "table option": (["--set", "solver.petsc_options.snes_max_it=50"], "solver.snes_max_it"),
    "command-line option": (["-fenicsgran_snes_rtol", "1e-3"], "solver.snes_rtol"),
    "the Picard solver's": (["-fenicsgran_picard_snes_linesearch_type", "bt"],
                            "-fenicsgran_picard_snes_linesearch_type would override "
                            "solver.linesearch"),
    "the Picard solver's limit": (["-fenicsgran_picard_snes_max_it", "5"],
                                  "set loading.picard_iterations instead"),
}


@pytest.mark.parametrize("case", PETSC_TWINS)
def test_a_petsc_option_of_a_checked_solver_key_is_refused(case, tmp_path, capsys):
    """``snes_max_it = 50`` under petsc_options beside ``solver.snes_max_it = 1`` ran 6
    Newton iterations a step, and summary.json recorded 1 (and 500 passed the key's range)."""
    args, key = PETSC_TWINS[case]
    err = _one_line_error(capsys, ["run", "biaxial", "-o", str(tmp_path / "o"), *args], key)
    assert "instead" in err and not (tmp_path / "o").exists()


def test_a_petsc_option_table_value_is_refused(tmp_path, capsys):
    _one_line_error(capsys, ["run", "biaxial", "-o", str(tmp_path / "o"), "--set",
                             "solver.petsc_options.pc_type.x=1"], "solver.petsc_options.pc_type")


@pytest.mark.parametrize("args", [["-o", ""], ["--model", "", "-o", "o"]])
def test_an_empty_name_is_refused_not_replaced_by_the_default(args, tmp_path, capsys,
                                                              monkeypatch):
    """``-o ''`` wrote into results/biaxial and ``--model ''`` ran the default model."""
    monkeypatch.chdir(tmp_path)
    assert cli.main(["run", "biaxial", *args]) == 2
    assert len(capsys.readouterr().err.strip().splitlines()) == 1
    assert not (tmp_path / "results").exists() and not (tmp_path / "o").exists()


def test_petsc_names_that_start_like_our_short_options_go_to_petsc():
    """-options_view and -help_intro are PETSc's (spelt as option names); an attached path with
    a / or a . stays ours."""
    petsc, ours = cli.split_petsc_options(
        ["-options_view", "-help_intro", "-omy/out_dir", "-cconf_1.toml", "-q"]
    )
    assert petsc == ["-options_view", "-help_intro"]
    assert ours == ["-omy/out_dir", "-cconf_1.toml", "-q"]


NOT_TABLES = {
    "material is a number": ("material = 1\n", "[material] must be a table"),
    "solver is a list": ("solver = [1, 2]\n", "[solver] must be a table"),
    "model is a list": ('model = ["nikolaevskii"]\n', "model must be a name"),
}


@pytest.mark.parametrize("case", NOT_TABLES)
def test_sections_of_the_wrong_kind_are_one_line_errors(case, tmp_path, capsys):
    text, key = NOT_TABLES[case]
    cfg = tmp_path / "bad.toml"
    cfg.write_text(text)
    _one_line_error(capsys, ["run", "biaxial", "-o", str(tmp_path / "o"), "-c", str(cfg)], key)


def test_a_dict_valued_model_override_is_a_one_line_error(tmp_path, capsys):
    _one_line_error(
        capsys, ["run", "biaxial", "-o", str(tmp_path / "o"), "--set", "model.x=1"],
        "model must be a name",
    )


def test_calibrate_into_a_missing_directory_is_a_one_line_error(tmp_path, capsys):
    _one_line_error(
        capsys,
        ["calibrate", "--mu", "0.5", "--nu", "0.2", "--toml", str(tmp_path / "no" / "c.toml")],
        "cannot write --toml",
    )


def test_unused_petsc_options_are_reported(run_cli, tmp_path):
    proc = run_cli(
        [
            "run",
            "biaxial",
            "-o",
            str(tmp_path / "o"),
            "--quiet",
            *FAST,
            "--set",
            "solver.petsc_options.ksp_typo=1",
            "-fenicsgran_snes_monitr",
            "-snes_monitor",
        ]
    )
    assert proc.returncode == 0, proc.stderr[-2000:]
    warning = [line for line in proc.stdout.splitlines() if "never used" in line]
    assert len(warning) == 1, proc.stdout[-2000:]
    for name in ("-fenicsgran_ksp_typo", "-fenicsgran_snes_monitr", "-snes_monitor"):
        assert name in warning[0]
    summary = json.loads((tmp_path / "o" / "summary.json").read_text())
    assert set(summary["unused_petsc_options"]) == {
        "-fenicsgran_ksp_typo",
        "-fenicsgran_snes_monitr",
        "-snes_monitor",
    }


def test_used_petsc_options_are_not_reported(run_cli, tmp_path):
    proc = run_cli(
        [
            "run",
            "biaxial",
            "-o",
            str(tmp_path / "o"),
            "--quiet",
            *FAST,
            "-fenicsgran_snes_linesearch_damping",
            "1.0",
            "--set",
            "solver.petsc_options.mat_mumps_icntl_14=40",
        ]
    )
    assert proc.returncode == 0, proc.stderr[-2000:]
    assert "never used" not in proc.stdout
    assert json.loads((tmp_path / "o" / "summary.json").read_text())["unused_petsc_options"] == []


BAD_FILES = {
    "config is a directory": (lambda d: ["-c", str(d)], "is a directory"),
    "config is binary": (lambda d: ["-c", "/bin/sh"], "not UTF-8"),
    "config is latin-1": (
        lambda d: ["-c", str(_write(d / "l1.toml", "[mesh]\n# d\xe9j\xe0\n".encode("latin-1")))],
        "not UTF-8",
    ),
    "mesh file is a directory": (lambda d: ["--set", f"mesh.file={d}"], "mesh.file"),
    "cylinder mesh file missing": (lambda d: ["--set", "mesh.file=no/such.msh"], "mesh.file"),
}


def _write(path, data: bytes):
    path.write_bytes(data)
    return path


@pytest.mark.parametrize("case", BAD_FILES)
def test_bad_files_are_one_line_errors(case, tmp_path, capsys):
    make, key = BAD_FILES[case]
    problem = "cylinder" if case.startswith("cylinder") else "biaxial"
    _one_line_error(capsys, ["run", problem, "-o", str(tmp_path / "o"), *make(tmp_path)], key)


def test_corrupt_mesh_file_is_a_one_line_error(tmp_path, capsys):
    bad = _write(tmp_path / "bad.msh", os.urandom(3000))
    _one_line_error(
        capsys,
        ["run", "biaxial", "-o", str(tmp_path / "o"), "--set", f"mesh.file={bad}"],
        "mesh.file",
    )


def _specimen_msh(path, width, height, groups=True):
    """A biaxial specimen .msh of the given size (optionally without its physical groups)."""
    import gmsh
    from geometries import rectangle

    gmsh.initialize()
    gmsh.option.setNumber("General.Terminal", 0)
    gmsh.model.add("s")
    rectangle.biaxial_specimen(
        gmsh.model, width=width, height=height, mesh_size=0.25, weak_zone_size=0.0
    )
    if not groups:
        gmsh.model.removePhysicalGroups([(1, rectangle.TOP)])
    gmsh.option.setNumber("Mesh.MshFileVersion", 4.1)
    gmsh.write(str(path))
    gmsh.finalize()
    return path


def _mesh_file_error(tmp_path, capsys, msh):
    """The one-line error of a biaxial run on the mesh file ``msh`` (it names mesh.file)."""
    args = ["run", "biaxial", "-o", str(tmp_path / "o"), "--set", f"mesh.file={msh}", "--set",
            "mesh.weak_zone_size=0"]
    return _one_line_error(capsys, args, "mesh.file")


def test_mesh_file_extent_must_match_the_configured_size(tmp_path, capsys):
    msh = _specimen_msh(tmp_path / "wide.msh", 1.5, 2.0)
    err = _mesh_file_error(tmp_path, capsys, msh)
    assert "1.5" in err and "mesh.width" in err


def test_mesh_file_missing_groups_are_named(tmp_path, capsys):
    msh = _specimen_msh(tmp_path / "nogroups.msh", 1.0, 2.0, groups=False)
    err = _mesh_file_error(tmp_path, capsys, msh)
    assert "top" in err


def test_matching_mesh_file_runs(tmp_path, run_cli):
    msh = _specimen_msh(tmp_path / "ok.msh", 1.0, 2.0)
    s = run_cli.problem(
        "biaxial",
        tmp_path / "o",
        f"mesh.file={msh}",
        "mesh.weak_zone_size=0",
        "loading.steps=4",
        "mesh.size=0.25",
    )
    assert s["converged"]


OUTDIRS = {
    "under a file": (lambda d: str(_write(d / "afile", b"x") / "out"), "cannot be created"),
    "a file": (lambda d: str(_write(d / "afile", b"x")), "not a directory"),
}


@pytest.mark.parametrize("case", OUTDIRS)
def test_output_directory_is_checked_before_the_mesh(case, tmp_path, capsys):
    make, text = OUTDIRS[case]
    _one_line_error(capsys, ["run", "biaxial", "-o", make(tmp_path), *FAST], text)


def test_read_only_output_directory(tmp_path, capsys):
    ro = tmp_path / "ro"
    ro.mkdir()
    ro.chmod(0o500)
    try:
        if os.access(ro, os.W_OK):
            pytest.skip("running as root: permissions do not stop writes")
        _one_line_error(capsys, ["run", "biaxial", "-o", str(ro), *FAST], "not writable")
    finally:
        ro.chmod(0o700)


def test_column_reports_steady_and_runs_until_steady(run_cli, tmp_path):
    """ϰ0 = 0.45, 12° above the onset slope: the default duration ends before the steady state
    (reported steady: false); until_steady goes on until the change over the last quarter is
    within the tolerance, and the profile then matches (5.9)."""
    common = ["material.kappa0=0.45", "loading.slope_deg=39.775"]
    short = run_cli.problem("inclined_plane", tmp_path / "short", *common)
    assert short["results"]["steady"] is False
    assert short["results"]["steady_change"] > short["config"]["loading"]["steady_tolerance"]
    long = run_cli.problem("inclined_plane", tmp_path / "long", *common,
                           "loading.until_steady=true")
    r = long["results"]
    assert r["steady"] is True and long["stop_reason"].startswith("steady")
    assert abs(r["steady_change"]) <= long["config"]["loading"]["steady_tolerance"]
    assert long["final_time"] > short["final_time"]
    assert r["steady_profile_rel_error"] < short["results"]["steady_profile_rel_error"] / 3
    assert r["steady_profile_rel_error"] < 0.01


FLOW_MATERIAL = {
    "the Hencky-cone solid's k": ("hencky_cone", ["material.k=1e3"], "material.k"),
    "the Hencky-cone solid's n": ("hencky_cone", ["material.n=7"], "material.n"),
    "the Nikolaevskii elasticity": ("nikolaevskii", ["material.E=1e9"], "material.E"),
    "the hardening's ep_star": ("nikolaevskii", ["material.ep_star=0.02"], "material.ep_star"),
    "a dilatant flowing cone": ("nikolaevskii", ["material.variant=constant_angles",
                                                 "material.psi_deg=5"], "material.psi_deg"),
    # the Hencky-cone model has its own densities: Q was the same with bulk_density = 2000
    "bulk_density beside the model's own": ("hencky_cone", ["loading.bulk_density=2000"],
                                            "loading.bulk_density"),
}


@pytest.mark.parametrize("case", FLOW_MATERIAL)
def test_hopper_flow_refuses_material_keys_its_flowing_limit_does_not_read(case, tmp_path,
                                                                           capsys):
    """The Eulerian driver reads only the flowing (critical-state) limit: k, μ, m, n, ϰ0 = 0.8 of
    the Hencky-cone solid gave a bit-identical discharge before; ψ ≠ 0 was refused only after
    the mesh was built."""
    model, overrides, key = FLOW_MATERIAL[case]
    args = ["run", "hopper_flow", "--model", model, "-o", str(tmp_path / "o")]
    for o in overrides:
        args += ["--set", o]
    _one_line_error(capsys, args, key)
    assert not (tmp_path / "o").exists()


def test_a_negative_petsc_option_value_goes_to_petsc():
    """``-fenicsgran_snes_divergence_tolerance -1`` (PETSc's "off") was split into an option
    and a stray "-1", which argparse refused."""
    petsc, ours = cli.split_petsc_options(
        ["run", "biaxial", "-fenicsgran_snes_divergence_tolerance", "-1", "-fenicsgran_x", "-.5",
         "-snes_monitor", "-o", "out"])
    assert petsc == ["-fenicsgran_snes_divergence_tolerance", "-1", "-fenicsgran_x", "-.5",
                     "-snes_monitor"]
    assert ours == ["run", "biaxial", "-o", "out"]
