"""Bad input: one-line error naming the key, exit code 2, nothing written."""
import pytest

from fenicsgran import cli
from fenicsgran.config import ConfigError, load_config

BAD = {
    "unknown key": (["material.bogus=1"], "material.bogus"),
    "unknown section": (["materail.E=1"], "materail"),
    "unassembled Jacobian for MUMPS": (["solver.linear_solver=mumps",
                                       "solver.jacobian_storage=unassembled"],
                                      "solver.jacobian_storage"),
    "negative viscosity": (["material.viscosity=-1.0"], "material.viscosity"),
    "zero viscosity": (["material.viscosity=0"], "material.viscosity"),
    "friction angle above 90": (["material.phi_deg=95"], "material.phi_deg"),
    "friction angle zero": (["material.phi_deg=0"], "material.phi_deg"),
    "dilatancy above friction": (["material.variant=constant_angles", "material.phi_deg=30",
                                  "material.psi_deg=35"], "material.psi_deg"),
    "ep_star zero": (["material.ep_star=0"], "material.ep_star"),
    "ep_star negative": (["material.ep_star=-0.01"], "material.ep_star"),
    "missing mesh file": (["mesh.file=no/such/mesh.msh"], "mesh.file"),
    "poisson ratio": (["material.nu=0.5"], "material.nu"),
    "wrong type": (["mesh.size=fine"], "mesh.size"),
    "bad choice": (["solver.linear_solver=cholesky"], "solver.linear_solver"),
    "alpha0 below alpha_star": (["material.alpha0=0.5", "material.alpha_star=0.7"],
                                "material.alpha0"),
    "strength noise above 30 %": (["mesh.strength_noise=0.5"], "mesh.strength_noise"),
    "zero noise correlation length": (["mesh.strength_noise_length=0"],
                                      "mesh.strength_noise_length"),
}


HOPPER_BAD = {
    "outlet wider than the bin": (["mesh.outlet_width=0.5"], "mesh.outlet_width"),
    "fill above the bin": (["mesh.fill_height=5.0"], "mesh.fill_height"),
    "fill a sliver above the converging section": (["mesh.half_angle_deg=15",
                                                    "mesh.fill_height=0.6"],
                                                   "mesh.fill_height"),
    "outlet element larger than the outlet": (["mesh.outlet_size=0.05"], "mesh.outlet_size"),
    "unknown wall": (["loading.wall=sticky"], "loading.wall"),
    "wall friction above 60": (["loading.wall_friction_deg=70"], "loading.wall_friction_deg"),
    "mesh quality limit above 1": (["loading.min_jacobian=1.2"], "loading.min_jacobian"),
}


CYLINDER_BAD = {
    "lateral weak zone above the top": (["mesh.weak_zone_at=lateral", "mesh.weak_zone_size=0.2",
                                         "mesh.weak_zone_elevation=0.95"],
                                        "mesh.weak_zone_elevation"),
    "weak zone elevation above 1": (["mesh.weak_zone_elevation=1.5"], "mesh.weak_zone_elevation"),
    "lateral segment in the meridian": (["mesh.weak_zone_at=lateral_segment"],
                                        "mesh.weak_zone_at"),
    "negative noise seed": (["mesh.strength_noise_seed=-1"], "mesh.strength_noise_seed"),
    "square section in the meridian": (["mesh.cross_section=square"], "mesh.cross_section"),
    "fixed faces y of a cylinder": (["mesh.formulation=3d", "loading.lateral_y=fixed"],
                                    "loading.lateral_y"),
}
TABLES = {"biaxial": BAD, "hopper": HOPPER_BAD, "cylinder": CYLINDER_BAD}
CASES = [(problem, case) for problem, table in TABLES.items() for case in table]


@pytest.mark.parametrize("problem,case", CASES)
def test_bad_value_is_one_line_naming_the_key(problem, case, tmp_path, capsys):
    overrides, key = TABLES[problem][case]
    out = tmp_path / "out"
    args = ["run", problem, "-o", str(out)]
    for o in overrides:
        args += ["--set", o]
    assert cli.main(args) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1, err
    assert key in err
    assert not out.exists()


def test_range_is_named():
    with pytest.raises(ConfigError,
                       match=r"material.viscosity = -1.0 is outside the allowed range \(0, inf\)"):
        load_config("biaxial", overrides=["material.viscosity=-1.0"])


@pytest.mark.parametrize("key", ["solver.linear_solver=gamg", "solver.dt_cut=0.1",
                                 "solver.jacobian_storage=assembled",
                                 "output.xdmf_every=1"])
def test_keys_the_flow_driver_ignores_are_refused(key):
    """hopper_flow's driver solves with MUMPS, continues in δ (no time steps) and writes its
    fields once: a solid-driver key given to it was accepted and silently ignored."""
    with pytest.raises(ConfigError, match=rf"{key.split('=')[0]} = .* is not used by hopper_flow"):
        load_config("hopper_flow", overrides=[key])
    load_config("hopper_flow", overrides=["solver.snes_max_it=30"])   # a key it reads
    load_config("biaxial", overrides=[key])                          # the solid driver's


def test_missing_config_file(tmp_path, capsys):
    assert cli.main(["run", "biaxial", "-c", str(tmp_path / "none.toml"), "-o",
                     str(tmp_path / "o")]) == 2
    assert "none.toml" in capsys.readouterr().err


def test_unknown_key_in_toml_file(tmp_path, capsys):
    f = tmp_path / "c.toml"
    f.write_text("[loading]\nconfining_presure = 1e5\n")
    assert cli.main(["run", "biaxial", "-c", str(f), "-o", str(tmp_path / "o")]) == 2
    assert "loading.confining_presure" in capsys.readouterr().err


def test_exit_code_through_the_console_entry(run_cli, tmp_path):
    proc = run_cli(["run", "biaxial", "--set", "material.viscosity=-3", "-o", str(tmp_path / "o")])
    assert proc.returncode == 2
    assert "material.viscosity" in proc.stderr
    assert not (tmp_path / "o").exists()


def test_overrides_and_file_resolve_in_order(tmp_path):
    f = tmp_path / "c.toml"
    f.write_text('[material]\nE = 2.0e7\nvariant = "constant_angles"\n')
    cfg = load_config("biaxial", file=f, overrides=["material.E=3e7"])
    assert cfg.material.E == 3e7 and cfg.material.variant == "constant_angles"
    assert cfg.as_dict()["material"]["E"] == 3e7


def test_list_command(capsys):
    assert cli.main(["list"]) == 0
    out = capsys.readouterr().out
    assert "biaxial" in out and "nikolaevskii" in out


def test_calibrate_command_writes_a_usable_config(tmp_path, capsys):
    toml = tmp_path / "cal.toml"
    assert cli.main(["calibrate", "--mu", "0.3", "--nu", "0.2", "--ep-star", "0.01", "--toml",
                     str(toml)]) == 0
    out = capsys.readouterr().out
    assert "yield ratio" in out and "[material]" in out
    cfg = load_config("cylinder", file=toml)
    assert cfg.model == "nikolaevskii" and cfg.material.variant == "hardening"
    assert cfg.material.alpha_star == pytest.approx(0.5505, abs=1e-4)   # sin 2 arctan 0.3


def test_calibrate_rejects_an_impossible_mapping(capsys):
    """Glass: first slip (α = 0.398) lies below α* = 0.55, outside the dense branch of (4.3)."""
    assert cli.main(["calibrate", "--mu", "0.3", "--nu", "0.2", "--alpha0-rule", "first_slip"]) == 2
    assert "alpha" in capsys.readouterr().err.lower()


def test_a_key_is_known_to_one_problem_and_not_to_another_whatever_its_value():
    """``has_config_key`` tells which of the ``--set`` a demo hands to two problems belong to a
    run of each; it looks at the key only, so that jointly valid values (α0 ≥ α*) pass."""
    from fenicsgran.config import has_config_key

    assert has_config_key("hopper_flow", None, "loading.nonlocal_length=0.005")
    assert not has_config_key("hopper", None, "loading.nonlocal_length=0.005")
    # alone, alpha0 = 0.6 is below the default alpha_star 0.72: the key is still known
    with pytest.raises(ConfigError, match="material.alpha0"):
        load_config("hopper", model="nikolaevskii", overrides=["material.alpha0=0.6"])
    assert has_config_key("hopper", "nikolaevskii", "material.alpha0=0.6")
    assert not has_config_key("hopper", "hencky_cone", "material.alpha0=0.6")
    assert has_config_key("hopper", None, "solver.petsc_options.ksp_rtol=1e-3")
    assert not has_config_key("hopper", None, "materail.E=1")
    assert not has_config_key("hopper", None, "material")
