"""Couette flow around a rotating rough cylinder (Hencky-cone seed §4): the flow-zone radius
r1 = r0 √(1 + 2ηω0ν0/p0), the torque M0 = 4πηA r1² of (4.3)-(4.4) and the inverse relations
(4.4)."""
import math

import numpy as np
import pytest

from fenicsgran import analytic_hencky as ah

# Newton takes 5–10 iterations a step in this problem; a higher cap avoids step cuts
COMMON = ("output.xdmf_every=0", "solver.snes_max_it=40")


def run(run_cli, outdir, *overrides, nprocs=1):
    return run_cli.problem("couette", outdir, *COMMON, *overrides, nprocs=nprocs)


CASES = {
    # defaults: r0 = 0.1 m, ω0 = 1 rad/s, p0 = 1e4 Pa, η = 1e4 Pa·s, ϰ0 = 0.5 (r1 = 0.2065 m)
    "default": {},
    # another friction, densities, viscosity, speed, pressure and radius (r1 = 0.0897 m)
    "other": {"material.kappa0": 0.4, "material.rho0": 1800.0, "material.rho_star": 1500.0,
              "material.eta": 5.0e3, "loading.angular_velocity": 2.0,
              "loading.axial_pressure": 2.0e4,
              "mesh.inner_radius": 0.05, "mesh.outer_radius": 0.3},
}


@pytest.mark.parametrize("case", list(CASES))
def test_flow_zone_radius_and_torque_match_43_44(run_cli, tmp_path, case):
    p = CASES[case]
    s = run(run_cli, tmp_path, *(f"{k}={v}" for k, v in p.items()))
    assert s["converged"]
    r = s["results"]
    r0, omega0 = p.get("mesh.inner_radius", 0.1), p.get("loading.angular_velocity", 1.0)
    eta, p0, kappa0 = p.get("material.eta", 1e4), p.get("loading.axial_pressure",
                                                        1e4), p.get("material.kappa0", 0.5)
    c = ah.couette_flow(r0, omega0, eta, p0, kappa0)
    nu0 = math.sqrt(1 / kappa0**2 - 4 / 3)
    assert c["r1"] == pytest.approx(r0 * math.sqrt(1 + 2 * eta * omega0 * nu0 / p0), rel=1e-12)
    assert r["predicted_flow_zone_radius"] == pytest.approx(c["r1"], rel=1e-12)
    assert r["predicted_torque"] == pytest.approx(c["M0"], rel=1e-12)
    r1, m0 = r["flow_zone_radius"], r["torque"]
    assert r1 == pytest.approx(c["r1"], rel=0.03), (r1, c["r1"])
    assert m0 == pytest.approx(c["M0"], rel=0.03), (m0, c["M0"])
    # the other measures of the same zone: 1 % angular velocity and the dilated zone
    assert r["flow_zone_radius_1pct"] == pytest.approx(r1, rel=0.03)
    assert r["dilated_radius"] == pytest.approx(r1, rel=0.01)
    # viscous flow zone (4.3): M0 = 4πηA r1² with the measured r1; inverse relations (4.4)
    assert r["torque_of_measured_radius"] == pytest.approx(m0, rel=0.01)
    assert r["inverse_eta"] == pytest.approx(eta, rel=0.01)
    assert r["inverse_nu0"] == pytest.approx(nu0, rel=0.03)
    # p1 = p0 (1 + 2/ν0²) of the seed, computed here: the defaults of the lid's p_f and the
    # radial p_lat are that p1 (inputs of the run), and the flow zone's −σ_rr returns it (the
    # imposed traction coming back: not a measurement of p1, which the run does not test)
    p1 = p0 * (1 + 2 / nu0**2)
    assert r["predicted_flow_zone_pressure"] == pytest.approx(p1, rel=1e-12)
    assert r["lid_flow_zone_pressure"] == pytest.approx(p1, rel=1e-12)
    assert r["lateral_pressure"] == pytest.approx(p1, rel=1e-12)
    assert r["flow_zone_pressure"] == pytest.approx(p1, rel=0.01)
    # angular velocity profile (4.3) with the measured r1, dead zone at rest
    prof = r["angular_velocity_profile"]
    rr, om = np.array(prof["r"]), np.array(prof["omega"])
    w = r["wall_angular_velocity"]
    A = w * r0**2 / (r1**2 - r0**2)
    inside, outside = rr < 0.95 * r1, rr > 1.05 * r1
    assert np.abs(om[inside] - A * (r1**2 / rr[inside] ** 2 - 1)).max() < 0.01 * omega0
    assert np.abs(om[outside]).max() < 1e-4 * omega0
    assert abs(r["steady_change"]) < 0.01
    assert (tmp_path / "angular_velocity_profile.png").is_file()


def test_no_comparison_where_the_predicted_flow_zone_passes_the_outer_radius(run_cli, tmp_path):
    """(4.3)–(4.4) are for an unbounded medium.  With p0 = 1e3 Pa the predicted r1 = 0.580 m is
    beyond R_out = 0.5 m (the full run's flow zone, pinned by the fixed outer boundary, ends at
    0.483 m: a −17 % "error"): the prediction is kept, the run is not compared with it, and a
    note says why.  The predictions come before the run; a few steps check the results."""
    from mpi4py import MPI

    from fenicsgran import registry
    from fenicsgran.config import load_config

    outside = ["loading.axial_pressure=1e3"]
    c = ah.couette_flow(0.1, 1.0, 1e4, 1e3, 0.5)
    assert c["r1"] > 0.5
    pred = registry.build_problem(load_config("couette", overrides=outside),
                                  MPI.COMM_WORLD).predictions(None)
    assert pred["predicted_flow_zone_radius"] == pytest.approx(c["r1"], rel=1e-12)
    assert pred["predicted_torque"] == pytest.approx(c["M0"], rel=1e-12)
    assert "outer_radius" in pred["closed_form_note"]
    # the defaults' r1 = 0.2065 m fits
    fits = registry.build_problem(load_config("couette"), MPI.COMM_WORLD).predictions(None)
    assert "closed_form_note" not in fits
    short = ("mesh.cells=8", "loading.duration=0.02", "loading.steps=2")
    r = run(run_cli, tmp_path / "outside", *outside, *short)["results"]
    assert r["predicted_flow_zone_radius"] == pytest.approx(c["r1"], rel=1e-12)
    assert r["closed_form_note"] == pred["closed_form_note"]
    assert r["flow_zone_radius_rel_error"] is None and r["torque_rel_error"] is None
    assert r["angular_velocity_profile"]["omega_predicted"] is None
    inside = run(run_cli, tmp_path / "inside", *short)["results"]
    assert inside["torque_rel_error"] is not None
    assert inside["angular_velocity_profile"]["omega_predicted"] is not None


@pytest.mark.mpi
def test_two_ranks_give_the_serial_flow(run_cli, mpirun_cmd, tmp_path):
    short = ("loading.duration=1.0", "loading.steps=100")
    res = {n: run(run_cli, tmp_path / f"np{n}", *short, nprocs=n)["results"] for n in (1, 2)}
    for key in ("flow_zone_radius", "flow_zone_radius_1pct", "dilated_radius", "torque",
                "flow_zone_pressure"):
        assert res[2][key] == pytest.approx(res[1][key], rel=1e-8), key
    assert res[2]["angular_velocity_profile"]["omega"] == pytest.approx(
        res[1]["angular_velocity_profile"]["omega"], rel=1e-8, abs=1e-12)
