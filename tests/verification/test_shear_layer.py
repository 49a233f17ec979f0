"""Plate moving over a deep granular layer (Hencky-cone seed §6): the flowing-layer thickness (6.2)
and its weightless-plate limit, the plate's shear stress q0 = η v0/a, the linear profile."""
import math

import numpy as np
import pytest

from fenicsgran import analytic_hencky as ah

# Newton takes 7–15 iterations a step in this problem; a higher cap avoids step cuts
COMMON = ("output.xdmf_every=0", "solver.snes_max_it=40")


def run(run_cli, outdir, *overrides, nprocs=1):
    return run_cli.problem("shear_layer", outdir, *COMMON, *overrides, nprocs=nprocs)


CASES = {
    # defaults: ϰ0 = 0.5, ρ0 = 1600, ρ* = 1280 kg/m³, η = 1e4 Pa·s, p0 = 1e4 Pa, v0 = 1 m/s
    # (a = 0.810 m)
    "default": {},
    # another friction, densities, viscosity, plate pressure and speed (a = 1.069 m)
    "other": {"material.kappa0": 0.4, "material.rho0": 1800.0, "material.rho_star": 1500.0,
              "material.eta": 5.0e3, "loading.plate_pressure": 5.0e3, "loading.plate_speed": 2.0},
}


@pytest.mark.parametrize("case", list(CASES))
def test_layer_thickness_matches_62(run_cli, tmp_path, case):
    p = CASES[case]
    s = run(run_cli, tmp_path, *(f"{k}={v}" for k, v in p.items()))
    assert s["converged"]
    r = s["results"]
    # the prediction is (6.2) with the model's ν0 = √(1/ϰ0² − 4/3) and ρ*
    kappa0 = p.get("material.kappa0", 0.5)
    nu0 = math.sqrt(1 / kappa0**2 - 4 / 3)
    a_62 = ah.plate_layer_thickness(p.get("loading.plate_pressure", 1e4),
                                    p.get("material.eta", 1e4),
                                    p.get("material.rho_star", 1280.0), 9.81, nu0,
                                    p.get("loading.plate_speed", 1.0))
    assert r["nu0"] == pytest.approx(nu0, rel=1e-12)
    assert r["predicted_layer_thickness"] == pytest.approx(a_62, rel=1e-12)
    a = r["layer_thickness"]
    assert a == pytest.approx(a_62, rel=0.03), (a, a_62)
    # the other two measurements of the same layer: 1 % velocity foot (0.99 a for a linear
    # profile) and the dilated zone
    assert r["layer_thickness_1pct"] == pytest.approx(0.99 * a, rel=0.01)
    assert r["dilated_thickness"] == pytest.approx(a, rel=0.01)
    # plate traction (Dirichlet reaction) = η v0/a of the measured layer, and q0 of (6.2)
    eta, v0 = p.get("material.eta", 1e4), p.get("loading.plate_speed", 1.0)
    assert r["shear_stress"] == pytest.approx(eta * r["plate_velocity"] / a, rel=0.01)
    assert r["shear_stress"] == pytest.approx(r["predicted_shear_stress"], rel=0.03)
    # limit state at the foot of the layer: q0/p1 = 1/ν0
    assert r["interface_stress_ratio"] == pytest.approx(1 / nu0, rel=0.03)
    # linear profile over the layer, dead zone at rest below it
    prof = r["velocity_profile"]
    d, v = np.array(prof["depth"]), np.array(prof["v1"])
    inside, below = d < 0.9 * a, d > 1.1 * a
    assert np.abs(v[inside] - r["plate_velocity"] * (1 - d[inside] / a)).max() < 0.01 * v0
    assert np.abs(v[below]).max() < 1e-3 * v0
    assert abs(r["steady_change"]) < 0.02
    assert (tmp_path / "velocity_profile.png").is_file()


def test_weightless_plate_limit(run_cli, tmp_path):
    """p0 = 0: a = √(η ν0 v0/(ρ* g)), the weight of the medium alone limits the layer."""
    s = run(run_cli, tmp_path, "loading.plate_pressure=0")
    r = s["results"]
    nu0 = math.sqrt(1 / 0.25 - 4 / 3)
    a_w = math.sqrt(1e4 * nu0 * 1.0 / (1280.0 * 9.81))
    assert r["predicted_layer_thickness_weightless"] == pytest.approx(a_w, rel=1e-12)
    assert r["predicted_layer_thickness"] == pytest.approx(a_w, rel=1e-12)   # (6.2) at p0 = 0
    assert r["layer_thickness"] == pytest.approx(a_w, rel=0.03)
    assert r["onset_shear_stress"] == 0.0
    assert r["shear_stress"] == pytest.approx(1e4 * r["plate_velocity"] / r["layer_thickness"],
                                              rel=0.01)


def test_no_prediction_where_the_critical_state_has_friction(run_cli, tmp_path):
    """(6.2) is the flow of a Newtonian layer at ρ* (ϰ(ρ*) = 0, the seed's (1.8)).  With the
    generalized law's ϰ* = 0.3 the layer grows to 1.42 m where (6.2) gives 0.81 m: no
    prediction is reported, and a note says why."""
    r = run(run_cli, tmp_path, "material.kappa_star=0.3")["results"]
    assert r["predicted_layer_thickness"] is None and r["layer_thickness_rel_error"] is None
    assert "friction 0.3" in r["closed_form_note"]
    assert r["layer_thickness"] > 1.0


def test_no_comparison_where_the_predicted_layer_does_not_fit_in_the_column(run_cli, tmp_path):
    """(6.2) is for a half-space; the column's reference depth is D = 3 m.  The layer of current
    thickness a at ρ* comes from a ρ*/ρ0 of it (the column stretches along x2): p0 = 0 and
    v0 = 10 m/s give a = 3.61 m from 2.89 m, which fits (the full run: a = 3.62 m, +0.4 %), and
    v0 = 15 m/s a = 4.42 m from 3.53 m, which does not: that prediction is kept, the run is not
    compared with it, and a note says why.  The predictions come before the run; a few steps
    check the results."""
    from mpi4py import MPI

    from fenicsgran import registry
    from fenicsgran.config import load_config

    nu0 = math.sqrt(1 / 0.25 - 4 / 3)
    predictions = {}
    for v0 in (10.0, 15.0):
        cfg = load_config("shear_layer", overrides=["loading.plate_pressure=0",
                                                    f"loading.plate_speed={v0}"])
        predictions[v0] = registry.build_problem(cfg, MPI.COMM_WORLD).predictions(None)
        a = ah.plate_layer_thickness(0.0, 1e4, 1280.0, 9.81, nu0, v0)
        assert predictions[v0]["predicted_layer_thickness"] == pytest.approx(a, rel=1e-12)
    assert 3.0 < predictions[10.0]["predicted_layer_thickness"] < 3.0 * 1600 / 1280
    assert "closed_form_note" not in predictions[10.0]
    assert predictions[15.0]["predicted_layer_thickness"] * 1280 / 1600 > 3.0
    assert "mesh.depth" in predictions[15.0]["closed_form_note"]
    short = ("mesh.cells=8", "loading.duration=0.02", "loading.steps=2",
             "loading.plate_pressure=0")
    r = run(run_cli, tmp_path / "deep", *short, "loading.plate_speed=15")["results"]
    assert r["predicted_layer_thickness"] == predictions[15.0]["predicted_layer_thickness"]
    assert r["closed_form_note"] == predictions[15.0]["closed_form_note"]
    assert r["layer_thickness_rel_error"] is None
    assert r["velocity_profile"]["v1_predicted"] is None
    fits = run(run_cli, tmp_path / "fits", *short, "loading.plate_speed=10")["results"]
    assert fits["layer_thickness_rel_error"] is not None
    assert fits["velocity_profile"]["v1_predicted"] is not None


@pytest.mark.mpi
def test_two_ranks_give_the_serial_layer(run_cli, mpirun_cmd, tmp_path):
    short = ("loading.duration=1.0", "loading.steps=100")
    res = {n: run(run_cli, tmp_path / f"np{n}", *short, nprocs=n)["results"] for n in (1, 2)}
    for key in ("layer_thickness", "layer_thickness_1pct", "dilated_thickness", "shear_stress",
                "interface_pressure"):
        assert res[2][key] == pytest.approx(res[1][key], rel=1e-8), key
    assert res[2]["velocity_profile"]["v1"] == pytest.approx(res[1]["velocity_profile"]["v1"],
                                                             rel=1e-8, abs=1e-12)
