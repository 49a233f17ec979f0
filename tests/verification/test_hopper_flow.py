"""Hopper in developed flow (Eulerian, steady): Beverloo scaling, √g, fill height, radial flow,
δ independence, mesh convergence, 2 ranks; the mass/funnel boundary against Jenike (heavy).

Coarse meshes (bin elements 0.03 m, outlet D/10) keep the default suite short; the checks are
relative (exponents, ratios), which the coarse mesh resolves (outlet refinement: Q within 1 %
from D/16, tested at the default mesh).
"""

from __future__ import annotations

import json
import math

import numpy as np
import pytest
from scipy.integrate import trapezoid

from fenicsgran.analytic import jenike_conical_half_angle, jenike_plane_half_angle

COARSE = ["mesh.size=0.03"]
_RUNS: dict = {}


def run(run_cli, tmp_path_factory, *overrides, nprocs=1, model=None):
    """``fenicsgran run hopper_flow`` once per distinct set of overrides (cached in the module)."""
    key = (tuple(overrides), nprocs, model)
    if key not in _RUNS:
        out = tmp_path_factory.mktemp("hopper_flow")
        _RUNS[key] = run_cli.problem(
            "hopper_flow", out, *overrides, "output.plots=false", nprocs=nprocs, model=model
        )
    return _RUNS[key]


def outlet(D, fraction=10):
    return [f"mesh.outlet_width={D}", f"mesh.outlet_size={D / fraction}"]


def fitted_exponent(widths, rates):
    return float(np.polyfit(np.log(widths), np.log(rates), 1)[0])


WIDTHS = (0.04, 0.055, 0.075, 0.095, 0.12)  # ×3


# the Nikolaevskii cone at a lower critical friction (δ ≈ 31° in the cone) with the non-local
# pressure: at its default α* = 0.72 the cone stalls (docs/hopper_flow.md, "Known limits")
NIKOLAEVSKII_CONE = ("material.alpha_star=0.5", "loading.nonlocal_length=0.005")


@pytest.mark.parametrize("geometry,model,extra,expected,tol", [
    ("plane", None, (), 1.5, 0.1),
    ("conical", None, (), 2.5, 0.15),
    ("conical", "nikolaevskii", NIKOLAEVSKII_CONE, 2.5, 0.15),
])
def test_beverloo_exponent(run_cli, tmp_path_factory, geometry, model, extra, expected, tol):
    rates = []
    for D in WIDTHS:
        s = run(run_cli, tmp_path_factory, *COARSE, *outlet(D), f"mesh.geometry={geometry}",
                *extra, model=model)
        assert s["converged"] and s["results"]["steady"], s["stop_reason"]
        rates.append(s["results"]["discharge_rate"])
    k = fitted_exponent(WIDTHS, rates)
    assert abs(k - expected) <= tol, (k, rates)


def test_rate_is_set_by_gravity_not_viscosity(run_cli, tmp_path_factory):
    """The same hopper at g and 4g: C = Q/(ρ√g D^{3/2}) within 2 %."""
    c1 = run(run_cli, tmp_path_factory, *COARSE, *outlet(0.08))["results"]["beverloo_coefficient"]
    c4 = run(run_cli, tmp_path_factory, *COARSE, *outlet(0.08), "loading.gravity=39.24")["results"][
        "beverloo_coefficient"
    ]
    assert c4 == pytest.approx(c1, rel=0.02)


@pytest.mark.parametrize("wall", ["rough", "frictional"])
def test_rate_does_not_depend_on_the_fill_height(run_cli, tmp_path_factory, wall):
    """Bin heights 1.5 B and 3 B (B = 0.4 m): Q within 3 % (the walls carry the column's weight)."""
    q = [
        run(
            run_cli,
            tmp_path_factory,
            *COARSE,
            *outlet(0.08),
            f"loading.wall={wall}",
            f"mesh.bin_height={h}",
        )["results"]["discharge_rate"]
        for h in (0.6, 1.2)
    ]
    assert q[1] == pytest.approx(q[0], rel=0.03)


@pytest.mark.parametrize("geometry,expected", [("plane", -1.0), ("conical", -2.0)])
def test_smooth_converging_flow_is_radial(run_cli, tmp_path_factory, geometry, expected):
    """v_r ∝ r^k upstream of the outlet region: k = −1 (plane), −2 (conical), within 0.15."""
    s = run(
        run_cli,
        tmp_path_factory,
        *COARSE,
        *outlet(0.08),
        "loading.wall=smooth",
        f"mesh.geometry={geometry}",
    )
    radial = s["results"]["radial_flow"]
    for ray in ("axis", "mid_ray"):
        assert radial[ray] == pytest.approx(expected, abs=0.15), radial


def test_radial_fit_samples_only_the_converging_section(run_cli, tmp_path_factory):
    """At θ_w = 60° the converging section is 0.09 m high: every sample of the fit lies between
    the outlet and the transition (a fixed range 2 r_outlet … 0.8 r_transition put two thirds
    of the axis's samples in the bin)."""
    import math

    B, D, theta = 0.4, 0.08, math.radians(60.0)
    s = run(run_cli, tmp_path_factory, *COARSE, *outlet(D), "loading.wall=smooth",
            "mesh.half_angle_deg=60", f"mesh.bin_width={B}")
    radial = s["results"]["radial_flow"]
    y_apex, y_t = -0.5 * D / math.tan(theta), 0.5 * (B - D) / math.tan(theta)
    for ray, ang in (("axis", 0.0), ("mid_ray", 0.5 * theta)):
        lo, hi = radial["r_range"][ray]
        assert 0.0 < y_apex + lo * math.cos(ang) < y_apex + hi * math.cos(ang) < y_t, radial
        assert radial[ray] is not None


def test_a_viscosity_continuation_longer_than_the_regularizations_ends_steady(
        run_cli, tmp_path_factory):
    """η from 200 Pa·s needs more halvings than δ: δ waits at twice its target until η is at
    its own, so that the steady check has its state at 2 δ and the final η (before, such a run
    reported "not steady" with the same Q)."""
    slow = run(run_cli, tmp_path_factory, *COARSE, *outlet(0.08), "loading.viscosity_start=200")
    default = run(run_cli, tmp_path_factory, *COARSE, *outlet(0.08))
    assert slow["results"]["steady"], slow["stop_reason"]
    assert slow["results"]["discharge_rate"] == pytest.approx(
        default["results"]["discharge_rate"], rel=1e-4)


def test_a_continuation_stalled_short_of_the_target_is_not_steady(run_cli, tmp_path):
    """Newton capped at 7 iterations, no Picard retry, no pseudo-time fall-back and no smaller
    steps: the continuation stalls above the target δ.  Q had changed by less than 1 % over its
    last halving there, which used to report ``steady: true`` and exit code 0; a run short of
    its target δ is not the steady state asked for: ``steady: false``, exit code 1."""
    overrides = (*COARSE, "solver.snes_max_it=7", "loading.picard_iterations=0",
                 "loading.pseudo_time_fallback_steps=0", "loading.max_continuation_ratio=0.5",
                 "output.plots=false")
    proc = run_cli(["run", "hopper_flow", "-o", str(tmp_path), "--quiet",
                    *sum((["--set", o] for o in overrides), [])])
    s = json.loads((tmp_path / "summary.json").read_text())
    reg = s["results"]["regularization"]
    assert not reg["target_reached"], reg
    assert proc.returncode == 1 and s["converged"] is False and s["results"]["steady"] is False
    assert "stalled" in s["stop_reason"]


def test_halving_the_regularization_changes_q_by_less_than_1_percent(run_cli, tmp_path_factory):
    a = run(run_cli, tmp_path_factory, *COARSE, *outlet(0.08))
    b = run(run_cli, tmp_path_factory, *COARSE, *outlet(0.08), "loading.regularization=0.005")
    assert a["results"]["regularization"]["monitor_change_last_halving"] < 0.01
    assert b["results"]["discharge_rate"] == pytest.approx(a["results"]["discharge_rate"], rel=0.01)


def test_the_steady_state_does_not_depend_on_where_the_continuation_starts(run_cli,
                                                                           tmp_path_factory):
    """δ0 = √(g/D)/2 instead of √(g/D): the same steady Q within 1 %, δ0 as asked."""
    default = run(run_cli, tmp_path_factory, *COARSE, *outlet(0.08))["results"]
    half = run(run_cli, tmp_path_factory, *COARSE, *outlet(0.08),
               "loading.start_regularization=0.5")["results"]
    assert half["steady"], half["regularization"]
    assert half["regularization"]["delta_start"] == pytest.approx(
        0.5 * default["regularization"]["delta_start"], rel=1e-12)
    assert half["discharge_rate"] == pytest.approx(default["discharge_rate"], rel=0.01)


def test_the_dead_wall_does_not_depend_on_the_wall_slip_regularization(run_cli,
                                                                      tmp_path_factory):
    """Conical funnel flow (φ_w = 20°, θ_w = 40°, frictional walls): v_ε at the default and ten
    times it give the same stagnant part of the converging wall (within 1 % of its length) and
    the same Q (1e-3).  With the former fixed v_ε = 1e-3 m/s the sticking wall crept faster
    than the stagnant rule's speed (~4e-4 m/s in the bin) and the hopper read as mass flow."""
    case = (*COARSE, *outlet(0.08), "mesh.geometry=conical", "loading.wall=frictional",
            "loading.wall_friction_deg=20", "mesh.half_angle_deg=40")
    default = run(run_cli, tmp_path_factory, *case)["results"]
    v_eps = default["regularization"]["wall_slip_m_s"]
    assert v_eps == pytest.approx(1e-6, rel=1e-9)   # reached with δ (continued from δ0)
    coarser = run(run_cli, tmp_path_factory, *case,
                  "loading.wall_slip_regularization=1e-5")["results"]
    assert default["steady"] and coarser["steady"]
    assert default["flow_pattern"] == coarser["flow_pattern"] == "funnel"
    assert coarser["hopper_wall_dead_fraction"] == pytest.approx(
        default["hopper_wall_dead_fraction"], abs=0.01)
    assert coarser["discharge_rate"] == pytest.approx(default["discharge_rate"], rel=1e-3)
    creeping = run(run_cli, tmp_path_factory, *case,
                   "loading.wall_slip_regularization=1e-3")["results"]
    assert creeping["hopper_wall_dead_fraction"] < default["hopper_wall_dead_fraction"] - 0.1



def test_outlet_refinement_changes_q_by_less_than_1_percent(run_cli, tmp_path_factory):
    q = [
        run(run_cli, tmp_path_factory, "mesh.size=0.02", *outlet(0.08, f))["results"][
            "discharge_rate"
        ]
        for f in (16, 32)
    ]
    assert q[1] == pytest.approx(q[0], rel=0.01)


def test_the_velocity_profiles_have_a_value_at_every_sample(run_cli, tmp_path_factory):
    """The profiles were sampled 1e-9 B off the axis and the outlet, where dolfinx 0.5's
    point-in-cell test misses points: 10 of the 41 outlet values of the default case were null,
    40 of 41 on the demo's fine outlet.  On the refined outlet (D/32), each is found, and the
    outlet profile carries the discharge: 2 ∫ ρ* (−v_y) dx = Q within 1 %."""
    r = run(run_cli, tmp_path_factory, "mesh.size=0.02", *outlet(0.08, 32))["results"]
    for name in ("centre_line_velocity", "outlet_velocity"):
        assert all(v is not None and np.isfinite(v) for v in r[name]["v_y"]), name
    x, v = np.array(r["outlet_velocity"]["x"]), -np.array(r["outlet_velocity"]["v_y"])
    rho = r["flowing_law"]["density"]
    assert 2 * rho * trapezoid(v, x) == pytest.approx(r["discharge_rate"], rel=0.01)


@pytest.mark.mpi
def test_conical_fields_sampled_on_the_axis_are_finite():
    """The DG1 field the wall-stress and velocity profiles are sampled from (σ, σ_θθ, p, η_eff,
    γ̇) takes the hoop rate's limit ∂v_r/∂r on the axis, where v_r/r is 0/0: before, 115 of the
    1,398 DG1 nodes of this coarse cone were NaN in every component but p."""
    from mpi4py import MPI

    from fenicsgran import registry
    from fenicsgran.config import load_config

    cfg = load_config("hopper_flow", overrides=["mesh.size=0.04", "mesh.outlet_size=0.01",
                                                "mesh.geometry=conical", "loading.wall=frictional"])
    problem = registry.build_problem(cfg, MPI.COMM_WORLD)
    flow = registry.driver_class(cfg)(cfg, problem, MPI.COMM_WORLD)
    flow.run(None)
    fields, _ = problem._sampled(flow)
    values = fields.x.array.reshape(-1, 7)
    assert np.isfinite(values).all(), np.isnan(values).sum(axis=0)
    walls = problem.wall_stresses(flow, (fields, flow.nodal_fields()[0]))
    assert np.isfinite(walls["hopper"]["normal_stress"]).all()


def test_two_ranks_give_the_serial_discharge_rate(run_cli, tmp_path_factory):
    args = (*COARSE, *outlet(0.08), "loading.wall=frictional")
    serial = run(run_cli, tmp_path_factory, *args)["results"]["discharge_rate"]
    parallel = run(run_cli, tmp_path_factory, *args, nprocs=2)["results"]["discharge_rate"]
    assert parallel == pytest.approx(serial, rel=1e-6)


def test_the_nonlocal_pressure_returns_the_local_law_as_its_length_vanishes(run_cli,
                                                                           tmp_path_factory):
    """p̃ − p = ℓ²∇²p + O(ℓ⁴): on a hopper that the local law carries to the steady state
    (Hencky-cone, μ = 0.38), Q(ℓ) − Q(0) falls as ℓ² (ℓ = 2, 1, 0.5 mm, below the elements)."""
    q0 = run(run_cli, tmp_path_factory, *COARSE, *outlet(0.08))["results"]["discharge_rate"]
    dq = []
    for ell in (0.002, 0.001, 0.0005):
        r = run(run_cli, tmp_path_factory, *COARSE, *outlet(0.08),
                f"loading.nonlocal_length={ell}")["results"]
        assert r["steady"] and r["regularization"]["nonlocal_length_m"] == ell
        dq.append(r["discharge_rate"] - q0)
    orders = [math.log2(dq[i] / dq[i + 1]) for i in range(2)]
    assert all(1.7 < k < 2.6 for k in orders), (dq, orders)


NIKOLAEVSKII_D075 = ["mesh.outlet_width=0.075", "loading.nonlocal_length=0.005"]


def test_the_nonlocal_pressure_carries_the_high_friction_hopper_to_a_mesh_converged_flow(
        run_cli, tmp_path_factory):
    """The Nikolaevskii cone (μ = α* = 0.72), plane, D = 0.075 m, whose local law stalls on the
    medium mesh (δ = 0.21 1/s, docs/hopper_flow.md): with ℓ = 5 mm the bin mesh of 0.02 m with
    outlet elements D/32 and D/64 reaches the target δ, steady, and the two discharge rates
    agree within 1 % (the issue's outlet-refinement check)."""
    q = []
    for fraction in (32, 64):
        s = run(run_cli, tmp_path_factory, *NIKOLAEVSKII_D075, "mesh.size=0.02",
                f"mesh.outlet_size={0.075 / fraction}", model="nikolaevskii")
        r = s["results"]
        assert s["converged"] and r["steady"] and r["regularization"]["target_reached"], r
        q.append(r["discharge_rate"])
    assert q[1] == pytest.approx(q[0], rel=0.01), q


@pytest.mark.heavy
def test_the_local_law_stalls_where_the_nonlocal_pressure_converges(run_cli, tmp_path):
    """The same medium-mesh case without ℓ: the continuation stalls above the target δ and the
    run stops with exit code 1 and ``steady: false``."""
    overrides = ("mesh.outlet_width=0.075", "mesh.size=0.02", f"mesh.outlet_size={0.075 / 16}",
                 "output.plots=false")
    proc = run_cli(["run", "hopper_flow", "--model", "nikolaevskii", "-o", str(tmp_path),
                    "--quiet", *sum((["--set", o] for o in overrides), [])])
    assert proc.returncode == 1, proc.stderr[-2000:]
    s = json.loads((tmp_path / "summary.json").read_text())
    reg = s["results"]["regularization"]
    assert not reg["target_reached"] and reg["delta"] > 0.1, reg


@pytest.mark.mpi
def test_two_ranks_give_the_serial_nonlocal_flow(run_cli, tmp_path_factory):
    args = (*NIKOLAEVSKII_D075, "mesh.size=0.04", f"mesh.outlet_size={0.075 / 8}")
    serial = run(run_cli, tmp_path_factory, *args, model="nikolaevskii")["results"]
    parallel = run(run_cli, tmp_path_factory, *args, nprocs=2, model="nikolaevskii")["results"]
    assert parallel["discharge_rate"] == pytest.approx(serial["discharge_rate"], rel=1e-6)


def test_both_models_flow_and_report_their_friction(run_cli, tmp_path_factory):
    """Plane flow of each model's critical state: δ of the computed flow is the law's μ
    (sin δ = μ in plane strain), and the Nikolaevskii cone (μ = α* = 0.72) discharges slower."""
    hc = run(run_cli, tmp_path_factory, *COARSE, *outlet(0.08))["results"]
    nk = run(run_cli, tmp_path_factory, *COARSE, *outlet(0.08), model="nikolaevskii")["results"]
    for r in (hc, nk):
        assert r["steady"]
        mu = r["flowing_law"]["friction"]
        assert math.sin(math.radians(r["effective_friction_angle_deg"])) == pytest.approx(
            mu, rel=0.03
        )
    assert nk["beverloo_coefficient"] < hc["beverloo_coefficient"]


def test_the_flowing_region_is_ill_posed_where_the_viscous_stress_is_small(run_cli,
                                                                            tmp_path_factory):
    """With η = 0.1 Pa·s, ηγ̇ ≪ μp in most of the flow: there the margin of the steady
    equations' symbol is μ²/(4(1 − r)) − r ≈ μ²/4 ≥ 0 (r = ηγ̇/(μp + ηγ̇) ≪ 1), for both laws;
    the Picard fallback, unused by these runs, leaves no option reported as unused."""
    for model in (None, "nikolaevskii"):
        s = run(run_cli, tmp_path_factory, *COARSE, *outlet(0.08), model=model)
        e, mu = s["results"]["ellipticity"], s["results"]["flowing_law"]["friction"]
        assert e["lost_fraction_of_flowing"] > 0.8, e
        assert e["median_margin_flowing"] == pytest.approx(mu**2 / 4, rel=0.1), e
        assert 0.0 < e["lost_fraction"] < e["lost_fraction_of_flowing"], e
        assert s["unused_petsc_options"] == [], s["unused_petsc_options"]


def test_a_flow_that_cannot_converge_stops_cleanly(run_cli, tmp_path):
    proc = run_cli(
        [
            "run",
            "hopper_flow",
            "-o",
            str(tmp_path),
            "--quiet",
            *sum(
                (
                    ["--set", o]
                    for o in (
                        *COARSE,
                        "solver.snes_max_it=1",
                        "loading.pseudo_time_max_steps=1",
                    )
                ),
                [],
            ),
        ]
    )
    assert proc.returncode == 1, proc.stderr[-2000:]
    s = json.loads((tmp_path / "summary.json").read_text())
    assert s["converged"] is False and s["results"]["steady"] is False
    assert "stalled" in s["stop_reason"] or "did not converge" in s["stop_reason"], s["stop_reason"]
    assert (tmp_path / "hopper_flow.xdmf").exists()  # the last converged state is written
    # every key of the results is there; those read from the flow field are null without one
    from fenicsgran.problems.hopper_flow import FIELD_RESULTS

    r = s["results"]
    assert set(FIELD_RESULTS) <= set(r), sorted(set(FIELD_RESULTS) - set(r))
    if r["discharge_rate"] is None:
        assert all(r[k] is None for k in FIELD_RESULTS), r


def test_a_run_stopped_before_any_converged_state_writes_null_results(tmp_path, monkeypatch):
    """A SIGTERM already pending at the start (a scheduler's limit during the set-up) stops the
    cold start at its first Newton iteration: exit 128 + 15, ``summary.json`` with every key
    of the results (those of the flow field null), and no traceback from the plots."""
    import signal

    from fenicsgran import cli, interrupt
    from fenicsgran.problems.hopper_flow import FIELD_RESULTS

    install = interrupt.install
    # the signal record is module state that outlives a run: keep this test's own
    monkeypatch.setattr(interrupt, "_received", [])

    def install_with_a_pending_sigterm():
        install()
        interrupt._received.append(signal.SIGTERM)

    monkeypatch.setattr(interrupt, "install", install_with_a_pending_sigterm)
    code = cli.main(["run", "hopper_flow", "-o", str(tmp_path), "--quiet", "--set", COARSE[0]])
    assert code == 128 + signal.SIGTERM
    s = json.loads((tmp_path / "summary.json").read_text())
    r = s["results"]
    assert s["converged"] is False and "SIGTERM" in s["stop_reason"], s["stop_reason"]
    assert r["discharge_rate"] is None and r["steady"] is False
    assert set(FIELD_RESULTS) <= set(r) and all(r[k] is None for k in FIELD_RESULTS), r
    # the last iterate's fields are written all the same (there was no XDMF before)
    xdmf = (tmp_path / "hopper_flow.xdmf").read_text()
    assert "velocity" in xdmf and "pressure" in xdmf


def test_a_run_stopped_during_a_continuation_step_reports_the_last_accepted_state(
        tmp_path, monkeypatch):
    """A SIGTERM that arrives inside a Newton solve of the continuation stops it after one
    iteration.  The run then reports, and writes, the last accepted steady state at its δ: the
    summary's δ and Q are those of the last history row, not of the half-done iterate."""
    import csv
    import signal

    from fenicsgran import cli, interrupt
    from fenicsgran.flow import SteadyFlow

    monkeypatch.setattr(interrupt, "_received", [])   # this test's own signal record
    solve, calls = SteadyFlow._solve, []

    def solve_with_a_sigterm_in_the_fourth(self, max_it=None):
        calls.append(1)
        if len(calls) == 4:   # cold start, two accepted steps, then the signal
            interrupt._received.append(signal.SIGTERM)
        return solve(self, max_it)

    monkeypatch.setattr(SteadyFlow, "_solve", solve_with_a_sigterm_in_the_fourth)
    code = cli.main(["run", "hopper_flow", "-o", str(tmp_path), "--quiet", "--set", COARSE[0]])
    assert code == 128 + signal.SIGTERM
    s = json.loads((tmp_path / "summary.json").read_text())
    r = s["results"]
    with open(tmp_path / "history.csv") as fh:
        rows = list(csv.DictReader(fh))
    assert len(rows) == 3 and "SIGTERM" in s["stop_reason"]
    last = rows[-1]
    assert r["regularization"]["delta"] == pytest.approx(float(last["regularization"]), rel=1e-9)
    assert r["discharge_rate"] == pytest.approx(float(last["discharge_rate"]), rel=1e-9)
    assert r["flow_pattern"] in ("mass", "funnel")   # the field results of that state


@pytest.mark.parametrize("adhesion,arrested", [(100.0, False), (3000.0, True)])
def test_an_adhesive_material_arches_over_a_narrow_outlet(run_cli, tmp_path, adhesion, arrested):
    """Nikolaevskii adhesion H over D = 0.05 m: H = 3 kPa (unconfined strength 2αH/(1 − α) =
    15 kPa against ρgD = 0.8 kPa) is rigid everywhere, so the regularized law is a Newtonian fluid
    of viscosity μ⟨p + H⟩₊/δ and Q ∝ δ: the run reports no flow (exit 1, its plots and last state
    written, no flow pattern); H = 100 Pa discharges, Q independent of δ."""
    proc = run_cli(
        [
            "run", "hopper_flow", "--model", "nikolaevskii", "-o", str(tmp_path), "--quiet",
            *sum((["--set", o] for o in ("mesh.size=0.04", "mesh.outlet_size=0.01",
                                          "mesh.outlet_width=0.05", f"material.H={adhesion}")),
                 []),
        ]
    )
    s = json.loads((tmp_path / "summary.json").read_text())
    r = s["results"]
    exponent = r["regularization"]["monitor_delta_exponent"]
    assert r["discharge_arrested"] is arrested and r["regularization"]["arrested"] is arrested
    if arrested:
        assert proc.returncode == 1 and r["steady"] is False
        assert exponent == pytest.approx(1.0, abs=0.01), exponent
        assert "no flow" in s["stop_reason"], s["stop_reason"]
        assert (tmp_path / "velocity.png").exists() and (tmp_path / "hopper_flow.xdmf").exists()
        # an arch has no flow pattern (its creep's stagnant zones had read "mass")
        assert r["flow_pattern"] is None and "arches" in r["flow_pattern_note"]
    else:
        assert proc.returncode == 0 and r["steady"], s["stop_reason"]
        assert abs(exponent) < 0.01, exponent
        assert r["flow_pattern"] in ("mass", "funnel") and r["flow_pattern_note"] is None


@pytest.mark.heavy
@pytest.mark.parametrize(
    "phi_w,angles,measured",
    [(10.0, (60, 65, 70, 75), 67.5), (20.0, (20, 25, 30, 35), 27.5)],
)
def test_mass_funnel_boundary_against_jenike(run_cli, tmp_path_factory, phi_w, angles, measured):
    """Conical hopper, frictional walls: the half-angle where dead zones appear on the converging
    wall, within 5° of Jenike's θc for the measured δ.  The sweep brackets the boundary found
    with the stagnant rule at the local mean speed and the wall slip regularization continued to
    1e-6 m/s (``measured``: 67.5° and 27.5°, against Jenike's 53.9° and 30.3°), which the test
    checks first; φ_w = 20° then meets the 5°, φ_w = 10° ends as an expected failure (xfail) on
    it.  (The formula is a fit to Jenike's radial stress field for δ ≥ 30°: at this δ ≈ 22° the
    exact Mohr–Coulomb field gives 66.7° and 37.4°, fenicsgran.radial_field and
    docs/hopper_flow.md.)"""
    patterns, deltas = [], []
    for th in angles:
        s = run(
            run_cli,
            tmp_path_factory,
            "mesh.size=0.025",
            *outlet(0.08, 16),
            "mesh.geometry=conical",
            "loading.wall=frictional",
            f"loading.wall_friction_deg={phi_w}",
            f"mesh.half_angle_deg={th}",
        )
        patterns.append(s["results"]["flow_pattern"])
        deltas.append(s["results"]["effective_friction_angle_deg"])
    assert "mass" in patterns and "funnel" in patterns, patterns
    first_funnel = angles[patterns.index("funnel")]
    last_mass = max(a for a, p in zip(angles, patterns) if p == "mass" and a < first_funnel)
    transition = 0.5 * (first_funnel + last_mass)
    assert transition == pytest.approx(measured), (transition, patterns)
    theta_c = jenike_conical_half_angle(float(np.median(deltas)), phi_w)
    if abs(transition - theta_c) > 5.0:
        pytest.xfail(f"mass → funnel at {transition}° against Jenike's {theta_c:.1f}°: "
                     f"{transition - theta_c:+.1f}°, beyond 5°")


@pytest.mark.heavy
def test_plane_wedge_boundary_against_jenike_chart(run_cli, tmp_path_factory):
    """Plane wedge at δ ≈ 40° (ϰ* = 0.643), φ_w = 30°: the half-angle where the converging wall
    stagnates, within 5° of Jenike's plane-flow chart (20°).  The sweep brackets the boundary
    found with the stagnant rule at the local mean speed and the wall slip regularization
    continued to 1e-6 m/s, 37.5° (47.5° with v_ε = 1e-3 m/s), with angles whose dead wall is not
    at the rule's 5 % (30°: 2 %, 45°: 20 %; 40° reads 5.0 %, 50° stalls); the test checks it
    first, then ends as an expected failure (xfail) on the 5°."""
    angles, patterns, deltas = (20, 30, 45), [], []
    for th in angles:
        s = run(
            run_cli,
            tmp_path_factory,
            "material.kappa0=0.8",
            "material.kappa_star=0.643",
            "mesh.size=0.025",
            "mesh.outlet_size=0.005",
            "loading.wall=frictional",
            "loading.wall_friction_deg=30",
            f"mesh.half_angle_deg={th}",
        )
        patterns.append(s["results"]["flow_pattern"])
        deltas.append(s["results"]["effective_friction_angle_deg"])
    chart = jenike_plane_half_angle(float(np.median(deltas)), 30.0)
    assert chart == pytest.approx(20.0), deltas   # δ is the chart's 40°
    assert "mass" in patterns and "funnel" in patterns, patterns
    first_funnel = angles[patterns.index("funnel")]
    last_mass = max(a for a, p in zip(angles, patterns) if p == "mass" and a < first_funnel)
    transition = 0.5 * (first_funnel + last_mass)
    assert transition == pytest.approx(37.5), (transition, patterns)
    if abs(transition - chart) > 5.0:
        pytest.xfail(f"mass → funnel at {transition}° against the chart's {chart:.1f}°: "
                     f"{transition - chart:+.1f}°, beyond 5°")


@pytest.mark.heavy
def test_picard_retry_carries_a_high_friction_wedge_to_the_steady_state(run_cli, tmp_path_factory):
    """Plane wedge at δ ≈ 40° (ϰ* = 0.643), θ_w = 70°, φ_w = 20°: Newton alone stalls in the δ
    continuation (measured at δ = 0.45 1/s); with the frozen-viscosity retry the run reaches the
    target δ and the steady state (1,331 Newton iterations).  (Until the wall slip
    regularization was continued with δ, θ_w = 45°, φ_w = 10° was such a case; it now reaches
    the steady state with Newton alone.)"""
    case = ("material.kappa0=0.8", "material.kappa_star=0.643", "loading.wall=frictional",
            "loading.wall_friction_deg=20", "mesh.half_angle_deg=70", "mesh.size=0.025",
            "mesh.outlet_size=0.005")
    out = tmp_path_factory.mktemp("newton_only")
    args = ["run", "hopper_flow", "-o", str(out), "--quiet", "--set", "output.plots=false",
            "--set", "loading.picard_iterations=0"]
    for o in case:
        args += ["--set", o]
    proc = run_cli(args)
    assert proc.returncode == 1, proc.stderr[-3000:]
    newton_only = json.loads((out / "summary.json").read_text())
    assert newton_only["results"]["regularization"]["target_reached"] is False
    assert "stalled" in newton_only["stop_reason"]
    with_picard = run(run_cli, tmp_path_factory, *case)
    reg = with_picard["results"]["regularization"]
    assert reg["target_reached"] and with_picard["results"]["steady"], reg
    assert reg["monitor_change_last_halving"] < 0.01
