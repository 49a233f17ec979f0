"""Hopper: filling against the hydrostatic and Janssen stresses, the flow pattern, clean stops,
2 ranks.

Filling checks compare the slice-averaged vertical stress in the bin with
ρ0 g z (smooth walls: exact slice equilibrium without wall shear) and with
Janssen's saturating profile (frictional walls).  Measured at the time of
writing: hydrostatic within 0.6 % (plane, default mesh, Hencky-cone) and
0.44 % (conical, h = 0.0125, Nikolaevskii 0.5 %); Janssen fits with rms
misfit 0.07 % (plane) and 0.2–0.4 % (conical), the fitted K 4–7 % below the
σ_n/σ_v measured at the wall, whose friction is 90 % mobilized (|τ_w|/(μ_w σ_n), the same
depth window as the fit; 94 % with a 100 times smaller slip regularization).
"""
import csv
import math
from pathlib import Path

import numpy as np
import pytest
from scipy.integrate import trapezoid

# the filling and 2 ms of discharge, the gate opened over the first 1 ms (an opening_time at or
# beyond discharge_max_time is refused: with the default 0.01 s the gate would still be closing)
SHORT = ["loading.discharge_max_time=0.002", "loading.opening_time=0.001"]


def assert_energy_bounded_by_gravity(outdir, moving=0.1):
    """Energy comes only from gravity: at every step the kinetic energy is at most the work
    gravity has done since the start (dissipation, stored and wall-penalty energy are ≥ 0)."""
    with open(Path(outdir) / "history.csv") as fh:
        rows = list(csv.DictReader(fh))
    kinetic = np.array([float(r["kinetic_energy"]) for r in rows])
    work = np.array([float(r["gravity_work"]) for r in rows])
    assert kinetic.max() > moving * work.max()          # the discharge has started to move
    assert np.all(kinetic <= work * (1 + 1e-9) + 1e-12)   # fill, open, discharge
COARSE = ["mesh.size=0.04", "mesh.outlet_size=0.016"]


@pytest.mark.parametrize("model,geometry,extra", [
    ("hencky_cone", "plane", []),
    ("nikolaevskii", "conical", ["mesh.size=0.0125"]),
])
def test_smooth_walls_give_the_hydrostatic_vertical_stress(run_cli, tmp_path, model, geometry,
                                                           extra):
    s = run_cli.problem("hopper", tmp_path, f"mesh.geometry={geometry}", "loading.wall=smooth",
                        *SHORT,
                        *extra, model=model)
    prof = s["results"]["filling"]
    assert len(prof["depth"]) >= 8
    assert prof["hydrostatic_max_rel_error"] < 0.01
    # σ_v = ρ0 g z, evaluated here, over the upper part of the fill (the lowest slices feel the
    # converging section); ρ0 is the Hencky-cone model's rho0, the bulk density for Nikolaevskii
    cfg = s["config"]
    rho0 = cfg["material"]["rho0"] if model == "hencky_cone" else cfg["loading"]["bulk_density"]
    z, sv = np.array(prof["depth"]), np.array(prof["vertical_stress"])
    upper = z <= 0.7 * z.max()
    assert upper.sum() >= 5
    hydrostatic = rho0 * cfg["loading"]["gravity"] * z[upper]
    assert np.max(np.abs(sv[upper] / hydrostatic - 1)) < 0.01
    assert s["results"]["stop_reason"] == "time limit"
    # 2 ms after the gate began to open (F ≈ I): the rate is ρ0 ∫ (−v_y) over the whole outlet,
    # the trapezoidal rule on the outlet nodes: both halves of the plane section (x ≥ 0 is
    # meshed), 2πx dx over the cone's outlet disc (measured 1.001 and 1.001: the rule's error;
    # 0.984 and 0.977 with the gate 2 ms into a 10 ms opening)
    ov = s["results"]["outlet_velocity"]
    x, down = np.array(ov["x"]), -np.array(ov["v_y"])
    if geometry == "plane":
        estimate = rho0 * 2 * trapezoid(down, x)
    else:
        estimate = rho0 * trapezoid(2 * np.pi * x * down, x)
    assert s["results"]["discharge_rate"] == pytest.approx(estimate, rel=0.04)
    # 2 ms is no discharge yet (the outlet centre moved 0.001 D of the 0.5 D): not classified
    assert s["results"]["flow_pattern"] is None and s["results"]["moving_fraction"] is None
    assert s["results"]["flow_pattern_note"].startswith("stopped before the discharge")


@pytest.mark.parametrize("geometry,model", [("plane", "hencky_cone"), ("conical", "hencky_cone")])
def test_frictional_walls_saturate_as_janssen(run_cli, tmp_path, geometry, model):
    s = run_cli.problem("hopper", tmp_path, f"mesh.geometry={geometry}", "loading.wall=frictional",
                        "loading.wall_friction_deg=20", *SHORT, model=model)
    prof = s["results"]["filling"]
    ratio = np.array(prof["vertical_stress"]) / np.array(prof["hydrostatic"])
    # the wall carries part of the weight, more with depth: σ_v/(ρ0 g z) falls steadily
    assert np.all(np.diff(ratio) < 0.005)
    assert ratio[-1] < 0.93
    jf = prof["janssen"]
    assert jf["rel_rms"] < 0.01
    # Janssen's K (wall normal stress over the slice-average σ_v) against the fit
    assert jf["K"] == pytest.approx(jf["wall_ratio_K"], rel=0.15)
    # the wall's ratios over the fit's own depth window (the slices of the upper 3/4 of the bin's
    # fill), recomputed here from the recorded wall stresses and the slice profile
    sn_sv, mobilization = wall_ratios_in_window(s)
    assert jf["wall_ratio_K"] == pytest.approx(np.median(sn_sv), rel=1e-12)
    assert jf["wall_friction_mobilization"] == pytest.approx(np.median(mobilization), rel=1e-12)
    # Janssen's wall friction is not fully mobilized (measured 0.90, plane and conical)
    assert 0.8 < jf["wall_friction_mobilization"] < 0.97
    # 2 ms after the opening the outlet has not discharged (0.0006 D; the plane hopper's fitted k
    # is that of the gate's release, −5e-4 1/s): no density prediction, and the note says so;
    # Harris's model is plane flow, so the cone's note says that too
    h = s["results"]["harris"]
    assert h["predicted_density_rate"] is None
    assert "before the discharge" in h["closed_form_note"]
    assert ("plane flow" in h["closed_form_note"]) == (geometry == "conical")


def wall_ratios_in_window(summary):
    """σ_n/σ_v and |τ_w|/(μ_w σ_n) of the bin-wall cells (above y_t + h) at reference depths
    z ≤ 0.75 (H_f − y_t − h), where σ_v > 5 % of its largest slice value, at the end of filling."""
    from geometries.hopper import transition_height
    m, ld = summary["config"]["mesh"], summary["config"]["loading"]
    prof, ws = summary["results"]["filling"], summary["results"]["wall_stresses_filled"]
    y_bin = transition_height(m["bin_width"], m["outlet_width"], m["half_angle_deg"]) + m["size"]
    y, sn, tau = (np.array(ws[k]) for k in ("y", "normal_stress", "shear_stress"))
    zs, svs = np.array(prof["depth"]), np.array(prof["vertical_stress"])
    z = m["fill_height"] - y
    sel = (y > y_bin) & (z <= 0.75 * (m["fill_height"] - y_bin))
    sv = np.interp(z[sel], zs, svs)
    ok = sv > 0.05 * svs.max()
    assert ok.sum() >= 5
    mu_w = math.tan(math.radians(ld["wall_friction_deg"]))
    return sn[sel][ok] / sv[ok], np.abs(tau[sel][ok]) / (mu_w * sn[sel][ok])


def test_wall_friction_mobilizes_fully_as_the_slip_regularization_falls(run_cli, tmp_path):
    """The fitted K is below the wall's σ_n/σ_v because the regularized friction
    tan φ_w p v_t/√(|v_t|² + v_ε²) is not fully mobilized at the end of the hold: with v_ε
    100 times smaller the mobilization rises (measured 0.897 → 0.939) and the fit comes nearer the
    wall ratio (K/wall ratio 0.933 → 0.972), which barely moves (0.381 → 0.382)."""
    runs = {e: run_cli.problem("hopper", tmp_path / e, "loading.wall=frictional",
                               "loading.wall_friction_deg=20", *SHORT,
                               f"loading.wall_slip_regularization={e}")["results"]["filling"]["janssen"]
            for e in ("1e-7", "1e-9")}
    loose, tight = runs["1e-7"], runs["1e-9"]
    assert tight["wall_friction_mobilization"] > loose["wall_friction_mobilization"] + 0.02
    assert tight["wall_ratio_K"] == pytest.approx(loose["wall_ratio_K"], rel=0.01)
    gap = {e: 1 - r["K"] / r["wall_ratio_K"] for e, r in runs.items()}
    assert 0 < gap["1e-9"] < 0.6 * gap["1e-7"], gap


@pytest.mark.heavy
def test_steep_smooth_hopper_mass_flow_shallow_rough_funnel_flow(run_cli, tmp_path):
    steep = run_cli.problem("hopper", tmp_path / "steep", "loading.wall=smooth",
                            "mesh.half_angle_deg=15",
                            *COARSE)
    shallow = run_cli.problem("hopper", tmp_path / "shallow", "loading.wall=rough",
                              "mesh.half_angle_deg=40",
                              "mesh.fill_height=0.6", *COARSE)
    for s in (steep, shallow):
        assert s["converged"]
        assert s["results"]["stop_reason"].startswith("the outlet centre has moved")
        assert s["results"]["outlet_displacement"] >= 0.5 * 0.08
        assert s["results"]["discharge_rate"] > 0
    assert_energy_bounded_by_gravity(tmp_path / "steep")
    assert_energy_bounded_by_gravity(tmp_path / "shallow")
    for s in (steep, shallow):
        # discharged: classified, and the Harris prediction is not refused for want of a discharge
        assert s["results"]["flow_pattern_note"] is None
        h = s["results"]["harris"]
        if h["predicted_density_rate"] is None:
            assert "discharge" not in h["closed_form_note"]
        else:
            assert h["predicted_density_rate"] == pytest.approx(
                -h["k"] * math.tan(math.radians(h["nu_deg"])), rel=1e-12)
    assert steep["results"]["flow_pattern"] == "mass"
    assert shallow["results"]["flow_pattern"] == "funnel"
    assert shallow["results"]["moving_fraction"] < steep["results"]["moving_fraction"] - 0.1


def test_discharge_stops_cleanly_at_the_mesh_quality_limit(run_cli, tmp_path):
    """Nikolaevskii model, conical hopper: stopped by det F, with every output written."""
    s = run_cli.problem("hopper", tmp_path, "mesh.geometry=conical", "loading.min_jacobian=0.995",
                        *COARSE, model="nikolaevskii")
    assert s["converged"]
    res = s["results"]
    assert res["stop_reason"].startswith("mesh quality limit")
    assert res["min_jacobian"] < 0.995
    assert res["outlet_displacement"] < 0.5 * 0.08
    assert res["discharge_rate"] > 0
    for name in ("hopper.xdmf", "history.csv", "wall_stresses.png", "outlet_velocity.png"):
        assert (Path(tmp_path) / name).is_file(), name
    assert_energy_bounded_by_gravity(tmp_path, moving=0.01)


def test_two_ranks_reproduce_the_serial_discharge_rate(run_cli, mpirun_cmd, tmp_path):
    runs = {n: run_cli.problem("hopper", tmp_path / f"np{n}", "loading.discharge_distance=0.2",
                               *COARSE,
                               nprocs=n) for n in (1, 2)}
    serial, parallel = (runs[n]["results"] for n in (1, 2))
    assert runs[2]["mpi_ranks"] == 2
    assert parallel["discharge_rate"] == pytest.approx(serial["discharge_rate"], rel=1e-6)
    assert parallel["wall_normal_stress_max"] == pytest.approx(serial["wall_normal_stress_max"],
                                                               rel=1e-6)
    assert runs[2]["steps"] == runs[1]["steps"]
    assert math.isfinite(serial["discharge_rate"])


def history(outdir):
    """The history.csv rows of a run, the numbers as floats."""
    with open(Path(outdir) / "history.csv") as fh:
        return [{k: (v if k == "stage" else float(v)) for k, v in r.items()}
                for r in csv.DictReader(fh)]


def test_an_arch_that_holds_is_not_classified_as_a_flow(run_cli, tmp_path):
    """Nikolaevskii with a large cohesion (material.H): the fill stays elastic and the opened
    outlet holds.  No flow pattern, no moving fraction and no Harris density prediction (the
    noise of an elastic sag is no flow); the run's smallest det F; and the work of the ramped
    gravity: the response is linear elastic (u ∝ g), so the work Σ g_k Δu_k of the first n of the
    ramp's N equal steps is n(n+1)/(N(N+1)) of the whole ramp's (the potential drop at full g,
    g ∫(−u_y), would be n/N)."""
    s = run_cli.problem("hopper", tmp_path, "material.H=1e6", "loading.discharge_max_time=0.1",
                        "loading.discharge_dt=0.005", *COARSE, model="nikolaevskii")
    res = s["results"]
    D = s["config"]["mesh"]["outlet_width"]
    assert res["stop_reason"] == "time limit"
    assert res["outlet_displacement"] < 1e-3 * D
    assert res["flow_pattern"] is None and res["moving_fraction"] is None
    assert res["flow_pattern_note"].startswith("no discharge")
    h = res["harris"]
    assert h["predicted_density_rate"] is None
    assert "no discharge" in h["closed_form_note"]
    rows = history(tmp_path)
    # the speed floor: nothing of the arrested fill counts as moving
    assert rows[-1]["moving_fraction"] == 0.0
    assert res["min_jacobian"] == pytest.approx(min(r["min_jacobian"] for r in rows), rel=1e-9)
    assert res["min_jacobian"] < rows[-1]["min_jacobian"]
    n_ramp = s["config"]["loading"]["fill_steps"]
    ramp = [r["gravity_work"] for r in rows[:n_ramp]]
    assert ramp[0] / ramp[-1] == pytest.approx(2 / (n_ramp * (n_ramp + 1)), rel=0.01)
    assert ramp[1] / ramp[-1] == pytest.approx(6 / (n_ramp * (n_ramp + 1)), rel=0.01)


def test_a_discharge_from_a_fill_in_the_converging_section(run_cli, tmp_path):
    """A fill that ends below the bin (H_f < y_t): classified once the outlet has moved the
    configured distance, but no Harris density prediction (the seed's field lives between
    vertical walls) and no filling profile (no bin)."""
    s = run_cli.problem("hopper", tmp_path, "mesh.fill_height=0.3", "loading.wall=frictional",
                        "loading.discharge_distance=0.02", *COARSE)
    res = s["results"]
    D = s["config"]["mesh"]["outlet_width"]
    assert res["stop_reason"].startswith("the outlet centre has moved")
    assert res["outlet_displacement"] >= 0.02 * D
    assert res["flow_pattern"] in ("mass", "funnel") and res["flow_pattern_note"] is None
    assert 0 < res["moving_fraction"] <= 1
    assert res["filling"] is None
    h = res["harris"]
    assert h["predicted_density_rate"] is None
    assert "converging section" in h["closed_form_note"]
    assert "no discharge" not in h["closed_form_note"]
