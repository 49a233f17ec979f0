"""Inclined-plane inputs and results keys from short runs (Hencky-cone seed §5): the rest
speed, the snapshot count, adhesion and the onset slope, the (5.9) keys of a model without a
Newtonian critical state, the velocity plot below the onset slope."""
import math

import pytest
from mpi4py import MPI

from fenicsgran import plotting
from fenicsgran.config import load_config
from fenicsgran.schema import ConfigError

NIK = ["material.variant=constant_angles", "material.phi_deg=30", "material.psi_deg=0"]
SHORT = ["mesh.cells=6", "loading.duration=0.2", "loading.steps=4", "loading.snapshots=2",
         "output.xdmf_every=0"]
STEADY_KEYS = ("steady_profile_rel_error", "steady_surface_velocity", "steady_thickness")


def short_run(tmp_path, *overrides, model=None):
    from fenicsgran.run import execute
    cfg = load_config("inclined_plane", model=model, overrides=[*SHORT, *overrides])
    return execute(cfg, str(tmp_path), MPI.COMM_WORLD)["results"]


def test_a_rest_speed_of_zero_is_refused():
    """``moving`` is surface speed > rest_speed: with 0 a layer at rest (round-off speed
    1.5e-12 m/s at 25°, below α0 = 31.5°) was reported moving."""
    with pytest.raises(ConfigError, match=r"loading.rest_speed = 0.0 is outside the allowed "
                                          r"range \(0, inf\)"):
        load_config("inclined_plane", overrides=["loading.rest_speed=0"])
    load_config("inclined_plane", overrides=["loading.rest_speed=1e-9"])


def test_more_snapshots_than_steps_are_refused():
    """One stretch profile per step at most: 8 snapshots in 4 steps recorded 7 without a word."""
    with pytest.raises(ConfigError) as err:
        load_config("inclined_plane", overrides=["loading.steps=4", "loading.snapshots=8"])
    assert "\n" not in str(err.value)
    assert "loading.snapshots = 8" in str(err.value) and "loading.steps = 4" in str(err.value)
    load_config("inclined_plane", overrides=["loading.steps=4", "loading.snapshots=4"])


@pytest.mark.parametrize("H", [0.0, 1.0e5])
def test_nikolaevskii_onset_slope_and_null_steady_keys(tmp_path, H):
    """Without adhesion the onset slope is arctan k, k = cos ψ sin φ/(1 − sin ψ sin φ) = 0.5 for
    φ = 30°, ψ = 0; with H > 0 it depends on the layer's weight against H (H = 1e5 Pa kept the
    layer at rest at 30° > 26.6°): null, with a note.  The model has no ρ*, η: the (5.9) keys
    are there and null, with a note."""
    r = short_run(tmp_path, *NIK, f"material.H={H}", "loading.slope_deg=30", model="nikolaevskii")
    if H == 0.0:
        assert r["onset_slope_deg"] == pytest.approx(math.degrees(math.atan(0.5)), rel=1e-9)
        assert "onset_slope_note" not in r
    else:
        assert "onset_slope_deg" in r and r["onset_slope_deg"] is None
        assert "material.H" in r["onset_slope_note"] and "26.57" in r["onset_slope_note"]
    for key in STEADY_KEYS:
        assert key in r and r[key] is None, key
    assert "(5.9)" in r["closed_form_note"]


def test_no_steady_profile_drawn_below_the_onset_slope(tmp_path, monkeypatch):
    """Below α0 = 31.5° the results null (5.9) (the layer is at rest): the velocity plot leaves
    the (5.9) curve out and its title says so; above, it draws it.  The axes name the height
    above the plane (ξ2 = 0 is the plane)."""
    drawn = {}

    def catch(fig, writer, filename, dpi=120):
        ax = fig.axes[0]
        drawn[filename] = {"labels": [line.get_label() for line in ax.get_lines()],
                           "title": ax.get_title(), "ylabel": ax.get_ylabel()}
        plotting.pyplot().close(fig)

    monkeypatch.setattr(plotting, "save", catch)
    for slope in (25.0, 45.0):
        drawn.clear()
        r = short_run(tmp_path / f"s{slope}", f"loading.slope_deg={slope}")
        plot = drawn["velocity_profile.png"]
        if slope < r["onset_slope_deg"]:
            assert r["steady_thickness"] is None
            assert "steady (5.9)" not in plot["labels"]
            assert "at rest" in plot["title"] and "(5.9)" in plot["title"]
            assert "at rest" in r["closed_form_note"] and "(5.9)" in r["closed_form_note"]
        else:
            assert r["steady_thickness"] is not None
            assert "steady (5.9)" in plot["labels"]
            assert "at rest" not in plot["title"]
            assert "closed_form_note" not in r
        assert "height above the plane" in plot["ylabel"]
        assert "height above the plane" in drawn["stretch_profiles.png"]["ylabel"]


def test_fewer_stretch_profiles_are_explained(tmp_path):
    """Steps allowed to grow past the nominal one (solver.max_dt_fraction = 4) pass several
    snapshot times: the profiles recorded are fewer than asked, and a note says why."""
    r = short_run(tmp_path, "loading.steps=4", "loading.snapshots=4",
                  "solver.max_dt_fraction=4", "solver.easy_iterations=100")
    profiles = r["stretch_profiles"]
    assert len(profiles) < 4
    assert f"{len(profiles)} of the 4" in r["stretch_profiles_note"]
    assert "same step" in r["stretch_profiles_note"]
