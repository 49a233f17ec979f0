"""Hopper inputs that cannot give a meaningful result are refused before the mesh (one-line
ConfigError naming the key), and the Janssen fit gives no K where the profile does not fix one."""
import math

import numpy as np
import pytest

from fenicsgran import analytic
from fenicsgran.config import ConfigError, load_config


@pytest.mark.parametrize("overrides,key,hint", [
    # μ_w = 0 leaves Janssen's K undetermined: a frictionless wall is the smooth one
    (["loading.wall=frictional", "loading.wall_friction_deg=0"], "loading.wall_friction_deg",
     'loading.wall = "smooth"'),
    # 3 slices leave 2 in the fit's window (the upper 3/4 of the bin's fill)
    (["loading.slices=3"], "loading.slices", "[4, 200]"),
    # the gate would still be (partly) closed when the run ends
    (["loading.opening_time=10", "loading.discharge_max_time=0.1"], "loading.opening_time",
     "loading.discharge_max_time"),
    (["loading.opening_time=0.1", "loading.discharge_max_time=0.1"], "loading.opening_time",
     "loading.discharge_max_time"),
    # the mesher ignores an outlet element coarser than the mesh; the wall contact's fade would not
    (["mesh.outlet_size=0.04", "mesh.size=0.01"], "mesh.outlet_size", "mesh.size"),
])
def test_hopper_refuses_inputs_without_a_meaningful_result(overrides, key, hint):
    with pytest.raises(ConfigError) as err:
        load_config("hopper", overrides=overrides)
    message = str(err.value)
    assert "\n" not in message
    assert message.startswith(key), message
    assert hint in message, message


@pytest.mark.parametrize("overrides", [
    ["loading.slices=4"],
    ["loading.opening_time=0", "loading.discharge_max_time=0.002"],
    ["loading.opening_time=0.001", "loading.discharge_max_time=0.002"],
    ["mesh.outlet_size=0.025", "mesh.size=0.025"],
    ["loading.wall=frictional", "loading.wall_friction_deg=0.5"],
    ["loading.wall=smooth"],
])
def test_hopper_accepts_the_limits(overrides):
    load_config("hopper", overrides=overrides)


def test_janssen_fit_gives_no_K_at_a_bound_of_its_search_or_without_wall_friction():
    """K is fitted on (1e-4, 5): an optimum on a bound is the search's edge, not a fit; with
    μ_w = 0 the profile does not depend on K at all."""
    gamma, R_h, mu_w = 1600 * 9.81, 0.2, math.tan(math.radians(20))
    z = np.linspace(0.02, 0.3, 9)
    # saturating faster than K = 5 allows: the optimum sits on the upper bound
    sv = analytic.janssen_vertical_stress(z, gamma, R_h, mu_w, 40.0)
    fit = analytic.janssen_fit(z, sv, gamma, R_h, mu_w)
    assert fit["K"] is None and fit["saturation_stress"] is None
    assert "bound" in fit["fit_note"]
    # above the hydrostatic stress (no saturation at all): the lower bound
    fit = analytic.janssen_fit(z, 1.2 * gamma * z, gamma, R_h, mu_w)
    assert fit["K"] is None and "bound" in fit["fit_note"]
    # a frictionless wall
    fit = analytic.janssen_fit(z, gamma * z, gamma, R_h, 0.0)
    assert fit["K"] is None and "mu_w = 0" in fit["fit_note"]
    # an interior optimum is a fit, without a note
    sv = analytic.janssen_vertical_stress(z, gamma, R_h, mu_w, 0.4)
    fit = analytic.janssen_fit(z, sv, gamma, R_h, mu_w)
    assert fit["K"] == pytest.approx(0.4, rel=1e-6) and fit["fit_note"] is None


def test_harris_density_is_predicted_only_where_the_seeds_premises_hold():
    """−k tan ν for a resolved k > 0 of a discharging plane fill that reaches the bin; None, with
    each unmet premise in the note, for no discharge, a fill in the converging section, or a k
    whose shear contrast across the half bin, k B/2, is not above the fit's rms misfit."""
    from fenicsgran.problems.hopper import harris_density_prediction

    k, nu, half_width = 5e-3, 31.5, 0.2          # k B/2 = 1e-3 m/s
    rate, note = harris_density_prediction(k, nu, "plane", discharge_note=None, fill_in_bin=True,
                                           half_width=half_width, misfit=1e-4)
    assert rate == pytest.approx(-k * math.tan(math.radians(nu)), rel=1e-12) and note is None
    cases = {"no discharge: the outlet centre moved 0.0004 D": dict(
                 discharge_note="no discharge: the outlet centre moved 0.0004 D"),
             "converging section": dict(fill_in_bin=False),
             "not resolved": dict(misfit=2e-3)}
    for words, premise in cases.items():
        kwargs = dict(discharge_note=None, fill_in_bin=True, half_width=half_width, misfit=1e-4)
        kwargs.update(premise)
        rate, note = harris_density_prediction(k, nu, "plane", **kwargs)
        assert rate is None and words in note, (words, note)
        assert "plane flow" not in note and "needs k > 0" not in note
    # every unmet premise is named
    rate, note = harris_density_prediction(-k, nu, "conical", discharge_note="stopped before the "
                                           "discharge", fill_in_bin=False)
    assert rate is None
    for words in ("plane flow", "stopped before the discharge", "converging section",
                  "needs k > 0"):
        assert words in note, words
