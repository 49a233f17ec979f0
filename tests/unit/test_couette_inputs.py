"""Couette inputs and predictions that need no full run (Hencky-cone seed §4): the lid's axial
pressure on the flow zone, the threshold torque M0* = 2π r0² p0/ν0 with any critical state, the
seed's p1 = p0 (1 + 2/ν0²) as the default pressures, and a measured radius outside the
column."""
import math

import pytest
from mpi4py import MPI

from fenicsgran import registry
from fenicsgran.config import load_config
from fenicsgran.schema import ConfigError

P0, R0, KAPPA0 = 1.0e4, 0.1, 0.5            # the defaults: axial pressure (Pa), r0 (m), ϰ0


def nu0_of(kappa0):
    """ν0 = √(1/ϰ0² − 4/3) of the seed's limit state (3.4)."""
    return math.sqrt(1 / kappa0**2 - 4 / 3)


def problem(*overrides):
    return registry.build_problem(load_config("couette", overrides=list(overrides)),
                                  MPI.COMM_WORLD)


@pytest.mark.parametrize("p_f", [1.0, 5.0e3, 9.999e3])
def test_a_lid_pressure_below_the_axial_pressure_is_refused(p_f):
    """0 < p_f < p0 gives the lid a negative stiffness K_z = (p_f − p0)/(κ* − 1) (with p_f = 1 Pa
    the run stalled with an "r1" of 0.78 m outside R_out = 0.5 m): refused in one line."""
    with pytest.raises(ConfigError) as err:
        load_config("couette", overrides=[f"loading.flow_zone_pressure={p_f}"])
    msg = str(err.value)
    assert "\n" not in msg
    assert "loading.flow_zone_pressure" in msg and "loading.axial_pressure" in msg
    assert "p_f ≥ p0" in msg


@pytest.mark.parametrize("p_f", [0.0, P0, 2.0e4])
def test_a_lid_pressure_of_zero_or_at_least_the_axial_pressure_is_accepted(p_f):
    """0 (the seed's p1), p0 (a uniform end pressure, K_z = 0) and above."""
    prob = problem(f"loading.flow_zone_pressure={p_f}")
    assert prob.lid_stiffness() >= 0.0


def test_nu0_and_threshold_torque_with_friction_at_the_critical_state():
    """M0* = 2π r0² p0/ν0 (§4: the state (3.4) on the cylinder at the onset of flow from rest, at
    ρ0) does not depend on the critical state: given with ϰ* = 0.3 too, where the flow-zone
    forms (4.3)–(4.4) are null."""
    nu0 = nu0_of(KAPPA0)
    m0_star = 2 * math.pi * R0**2 * P0 / nu0
    for kappa_star in (0.0, 0.3):
        pred = problem(f"material.kappa_star={kappa_star}").predictions(None)
        assert pred["nu0"] == pytest.approx(nu0, rel=1e-12), kappa_star
        assert pred["threshold_torque"] == pytest.approx(m0_star, rel=1e-12), kappa_star
    assert pred["predicted_flow_zone_radius"] is None and pred["predicted_torque"] is None
    assert pred["predicted_flow_zone_pressure"] is None
    assert "friction 0.3" in pred["closed_form_note"]


def test_the_default_pressures_are_the_seeds_p1():
    """p1 = p0 (1 + 2/ν0²) computed here from ϰ0: the default of the lid's p_f and of the radial
    p_lat, and ``predicted_flow_zone_pressure``; an explicit p_lat replaces only p_lat."""
    for kappa0, p0 in ((KAPPA0, P0), (0.4, 2.0e4)):
        p1 = p0 * (1 + 2 / nu0_of(kappa0) ** 2)
        prob = problem(f"material.kappa0={kappa0}", f"loading.axial_pressure={p0}")
        assert prob.flow_zone_pressure() == pytest.approx(p1, rel=1e-12)
        assert prob.lateral_pressure() == pytest.approx(p1, rel=1e-12)
        assert prob.predictions(None)["predicted_flow_zone_pressure"] == pytest.approx(p1,
                                                                                       rel=1e-12)
        other = problem(f"material.kappa0={kappa0}", f"loading.axial_pressure={p0}",
                        "loading.lateral_pressure=12000")
        assert other.lateral_pressure() == 12000.0
        assert other.flow_zone_pressure() == pytest.approx(p1, rel=1e-12)


def test_a_measured_radius_outside_the_column_is_null(tmp_path, monkeypatch):
    """An ω moment that inverts to an r1 beyond the column's outer radius (here forced: the
    inversion made to return r1 = 10 r0 = 1 m, R_out = 0.5 m) is no flow zone (4.3): r1 and what
    is computed from it are null, and a note says why.  A short run in this process."""
    from fenicsgran.problems import couette
    from fenicsgran.run import execute

    monkeypatch.setattr(couette, "radius_of_moment", lambda moment: 10.0)
    cfg = load_config("couette", overrides=["mesh.cells=8", "loading.duration=0.02",
                                            "loading.steps=2", "solver.snes_max_it=40",
                                            "output.xdmf_every=0"])
    r = execute(cfg, str(tmp_path), MPI.COMM_WORLD)["results"]
    for key in ("flow_zone_radius", "flow_zone_radius_rel_error", "torque_of_measured_radius",
                "inverse_nu0", "inverse_eta", "interface_shear_ratio", "flow_zone_pressure"):
        assert key in r and r[key] is None, key
    assert "outer radius" in r["flow_zone_radius_note"]
    assert r["torque"] is not None and r["threshold_torque"] is not None
