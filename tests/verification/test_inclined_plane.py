"""Inclined plane (Hencky-cone seed §5): onset slope, dilation from the bottom up, steady
profile (5.9)."""
import math

import numpy as np
import pytest

from fenicsgran import analytic_hencky as ah
from fenicsgran.config import load_config


def run(run_cli, outdir, *overrides, model=None, nprocs=1):
    return run_cli.problem("inclined_plane", outdir, "output.xdmf_every=0", *overrides,
                           model=model, nprocs=nprocs)


def onset_slope(kappa0):
    """cot α0 = ν0 = √(1/ϰ0² − 4/3)."""
    return math.degrees(math.atan(1 / math.sqrt(1 / kappa0**2 - 4 / 3)))


@pytest.mark.parametrize("kappa0", [0.5, 0.4])
def test_layer_rests_below_and_flows_above_the_onset_slope(run_cli, tmp_path, kappa0):
    a0 = onset_slope(kappa0)
    below = run(run_cli, tmp_path / "below", f"material.kappa0={kappa0}",
                f"loading.slope_deg={a0 - 3}",
                "loading.duration=1.0", "loading.steps=20")
    above = run(run_cli, tmp_path / "above", f"material.kappa0={kappa0}",
                f"loading.slope_deg={a0 + 3}",
                "loading.duration=1.0", "loading.steps=20")
    assert below["results"]["onset_slope_deg"] == pytest.approx(a0, rel=1e-12)
    assert below["results"]["moving"] is False
    assert abs(below["results"]["surface_velocity"]) < 1e-6
    # at rest the layer is steady (its round-off speed measured against rest_speed), and there
    # is no flow to compare with (5.9)
    assert below["results"]["steady"] is True
    assert below["results"]["steady_profile_rel_error"] is None
    assert above["results"]["moving"] is True
    assert above["results"]["thickness"] > 1.0 + 1e-3        # dilated


def test_layer_dilates_from_the_bottom_up(run_cli, tmp_path):
    s = run(run_cli, tmp_path, "loading.duration=1.0", "loading.steps=40", "loading.snapshots=4")
    first = s["results"]["stretch_profiles"][0]
    xi, k = np.array(first["xi2"]), np.array(first["stretch"])
    bottom, top = k[xi < 0.2].mean(), k[xi > 0.8].mean()
    assert bottom > top + 0.01, (bottom, top)
    # the dilation front moves up: later profiles are dilated higher in the layer
    later = s["results"]["stretch_profiles"][-1]
    assert np.mean(np.array(later["stretch"])[np.array(later["xi2"]) > 0.5]) > np.mean(k[xi > 0.5])


def test_steady_profile_matches_59_and_converges_with_refinement(run_cli, tmp_path):
    """Default resolution (P2, 40 cells): relative L2 error against (5.9) below 1%.
    P1 on 5, 10, 20 cells: the error falls with refinement."""
    steady = run(run_cli, tmp_path / "p2", "loading.duration=12", "loading.steps=100")
    assert steady["converged"]
    assert steady["results"]["steady_profile_rel_error"] < 0.01
    # (5.9) evaluated here, from the configuration, against the nodal profile of the run
    cfg = load_config("inclined_plane")
    mat = cfg.material
    a_star = cfg.mesh.thickness * mat.rho0 / mat.rho_star     # a* = a0 κ*, κ* = ρ0/ρ*
    prof = steady["results"]["velocity_profile"]
    x2, v1 = np.array(prof["x2"]), np.array(prof["v1"])
    v_ex = ah.inclined_plane_steady_velocity(x2, cfg.loading.slope_deg, mat.rho_star,
                                             cfg.loading.gravity, a_star, mat.eta)
    # dilated towards ρ* (1.5 % short at t = 12 s: the top, where the shear rate vanishes,
    # dilates last; the profile is flat there)
    assert cfg.mesh.thickness < x2.max() < a_star
    assert x2.max() == pytest.approx(a_star, rel=0.02)
    assert np.sqrt(np.mean((v1 - v_ex) ** 2) / np.mean(v_ex**2)) < 0.01
    assert steady["results"]["surface_velocity"] == pytest.approx(v_ex[np.argmax(x2)], rel=0.02)
    assert steady["results"]["steady_surface_velocity"] == pytest.approx(
        float(ah.inclined_plane_steady_velocity(a_star, cfg.loading.slope_deg, mat.rho_star,
                                                cfg.loading.gravity, a_star, mat.eta)), rel=1e-12)
    errors = []
    for n in (5, 10, 20):
        s = run(run_cli, tmp_path / f"p1_{n}", f"mesh.cells={n}", "mesh.degree=1",
                "mesh.quadrature_degree=2", "loading.duration=30", "loading.steps=100")
        errors.append(s["results"]["steady_profile_rel_error"])
    assert errors[0] > errors[1] > errors[2], errors


def test_no_steady_prediction_where_the_critical_state_has_friction(run_cli, tmp_path):
    """(5.9) is the steady flow of a Newtonian layer at ρ*; with the generalized law's
    ϰ* = 0.3 the layer had reached 2.9 m against (5.9)'s 1.25 m (a 214 % "error"): no steady
    prediction, and a note says why."""
    r = run(run_cli, tmp_path, "material.kappa_star=0.3")["results"]
    assert r["steady_thickness"] is None and r["steady_profile_rel_error"] is None
    assert "friction 0.3" in r["closed_form_note"]


def test_no_seed_ode_in_the_stretch_plot_where_the_critical_state_has_friction(tmp_path,
                                                                                monkeypatch):
    """(5.5) is written with the law (1.8), ϰ* = 0: with ϰ* = 0.3 the stretch plot carries the FE
    profiles alone (no dashed (5.5) curves, none computed), with ϰ* = 0 one (5.5) curve per FE
    profile.  A short run in this process, the figures caught before they are saved."""
    from mpi4py import MPI

    from fenicsgran import plotting
    from fenicsgran.problems.inclined_plane import InclinedPlane
    from fenicsgran.run import execute

    drawn, computed = {}, {}

    def catch(fig, writer, filename, dpi=120):
        drawn[filename] = {"styles": [line.get_linestyle() for line in fig.axes[0].get_lines()],
                           "title": fig.axes[0].get_title()}
        plotting.pyplot().close(fig)

    ode_profiles = InclinedPlane._ode_profiles

    def spy(self):
        computed["ode"] = ode_profiles(self)
        return computed["ode"]

    monkeypatch.setattr(plotting, "save", catch)
    monkeypatch.setattr(InclinedPlane, "_ode_profiles", spy)
    short = ["mesh.cells=6", "loading.duration=0.2", "loading.steps=4", "loading.snapshots=2",
             "output.xdmf_every=0"]
    for kappa_star in (0.0, 0.3):
        drawn.clear(), computed.clear()
        cfg = load_config("inclined_plane", overrides=[*short, f"material.kappa_star={kappa_star}"])
        summary = execute(cfg, str(tmp_path / f"ks{kappa_star}"), MPI.COMM_WORLD)
        plot = drawn["stretch_profiles.png"]
        fe = [s for s in plot["styles"] if s == "-"]
        seed = [s for s in plot["styles"] if s == "--"]
        assert len(fe) == len(summary["results"]["stretch_profiles"]) == 2
        if kappa_star == 0.0:
            assert computed["ode"] is not None and len(seed) == len(fe)
            assert "(5.5)" in plot["title"]
        else:
            assert computed["ode"] is None and seed == []
            assert "closed_form_note" in summary["results"]


def test_nikolaevskii_on_the_inclined_plane(run_cli, tmp_path):
    """The same problem with the Nikolaevskii model: its onset slope is arctan of its (5.5)
    ratio k = cos ψ sin φ/(1 − sin ψ sin φ); the layer rests below it and flows above it."""
    common = ["material.variant=constant_angles", "material.phi_deg=30", "material.psi_deg=0",
              "loading.duration=2", "loading.steps=40"]
    rest = run(run_cli, tmp_path / "rest", *common, "loading.slope_deg=24", model="nikolaevskii")
    flow = run(run_cli, tmp_path / "flow", *common, "loading.slope_deg=30", model="nikolaevskii")
    assert rest["results"]["onset_slope_deg"] == pytest.approx(math.degrees(math.atan(0.5)),
                                                               rel=1e-9)
    assert rest["results"]["moving"] is False
    assert flow["results"]["moving"] is True


@pytest.mark.mpi
def test_two_ranks_give_the_serial_layer(run_cli, mpirun_cmd, tmp_path):
    res = {n: run(run_cli, tmp_path / f"np{n}", "loading.duration=1.0", "loading.steps=20",
                  nprocs=n)
           for n in (1, 2)}
    assert res[2]["results"]["surface_velocity"] == pytest.approx(
        res[1]["results"]["surface_velocity"], rel=1e-6)
    assert res[2]["results"]["thickness"] == pytest.approx(res[1]["results"]["thickness"], rel=1e-9)


TRANSIENT_CASES = {
    # the seed's Fig. 6 case: R = 1 (v0 = ρ0 g a0²/η), α = 45°, m = 0, ϰ0 = 0.5, κ* = 1.25, n = 0.5
    "fig6": {"material.kappa0": 0.5, "material.rho0": 1600.0, "material.rho_star": 1280.0,
             "material.n": 0.5, "material.eta": 1.0e4, "material.m": 0.0,
             "mesh.thickness": 1.0, "loading.slope_deg": 45.0, "loading.duration": 2.0},
    # other parameters: thinner, denser layer, other slope, linear friction law, bulk viscosity
    "other": {"material.kappa0": 0.45, "material.rho0": 1800.0, "material.rho_star": 1500.0,
              "material.n": 1.0, "material.eta": 5.0e3, "material.m": 2.0e3,
              "mesh.thickness": 0.5, "loading.slope_deg": 40.0, "loading.duration": 1.0},
}


@pytest.mark.parametrize("case", list(TRANSIENT_CASES))
def test_transient_stretch_matches_the_seed_ode(run_cli, tmp_path, case):
    """κ(t, ξ2) of the FE layer (k = μ = 1e8 Pa: nearly rigid particles) against an
    independent scipy integration of the seed's ODE (5.5) at the same depths and times."""
    from fenicsgran.analytic_hencky import inclined_plane_transient
    p = TRANSIENT_CASES[case]
    s = run(run_cli, tmp_path, *(f"{k}={v}" for k, v in p.items()), "loading.steps=80",
            "loading.snapshots=4")
    a0, g = p["mesh.thickness"], 9.81
    R = p["material.rho0"] * g * a0**2 / p["material.eta"]     # with v0 = 1 m/s
    worst = 0.0
    for snap in s["results"]["stretch_profiles"]:
        xi = np.array(snap["xi2"])
        k_fe = np.array(snap["stretch"])
        k_ode = inclined_plane_transient(xi / a0, [snap["time"] / a0], p["loading.slope_deg"], R,
                                         p["material.m"] / p["material.eta"], p["material.kappa0"],
                                         p["material.rho0"] / p["material.rho_star"],
                                         p["material.n"])[0]
        assert (k_ode - 1).max() > 0.02                                 # a real dilation to compare
        err = np.abs(k_fe - k_ode).max()
        worst = max(worst, err / (k_ode - 1).max())
        assert err < 0.01, (snap["time"], err)
    assert worst < 0.05, worst
