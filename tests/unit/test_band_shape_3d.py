"""Conical vs planar classification of a band in a 3D cylinder (synthetic fields)."""
import math

import numpy as np
import pytest
from mpi4py import MPI

from fenicsgran.problems.cylinder import classify_band_3d, inclination_across_strike


def cloud(n=20000, R=0.5, H=2.0, seed=3):
    rng = np.random.default_rng(seed)
    r = R * np.sqrt(rng.random(n))
    th = 2 * math.pi * rng.random(n)
    return np.column_stack([r * np.cos(th), r * np.sin(th), H * rng.random(n)])


def classify(x3, w):
    """classify_band_3d on equal point volumes: the shape and the band in its chosen projection."""
    shape, _, band = classify_band_3d(x3, w, bin_width=0.03, min_sharpness=3.0,
                                      comm=MPI.COMM_WORLD)
    return shape, band


def test_conical_band_is_recognised_with_its_semi_angle():
    x3 = cloud()
    r, z = np.hypot(x3[:, 0], x3[:, 1]), x3[:, 2]
    semi = 35.0                      # cone apex on the axis at z = 0.4, opening upward
    dist = (z - 0.4) * math.sin(math.radians(semi)) - r * math.cos(math.radians(semi))
    w = np.exp(-(dist / 0.02) ** 2)
    shape, band = classify(x3, w)
    assert shape["band_shape"] == "conical"
    assert 90.0 - band.inclination_deg == pytest.approx(semi, abs=1.0)


def test_planar_band_is_recognised_with_its_orientation():
    x3 = cloud()
    az, incl = 60.0, 55.0            # plane normal in the vertical plane of azimuth 60°
    e = np.array([math.cos(math.radians(az)), math.sin(math.radians(az))])
    s = x3[:, :2] @ e
    dist = (x3[:, 2] - 1.0) * math.cos(math.radians(incl)) - s * math.sin(math.radians(incl))
    w = np.exp(-(dist / 0.02) ** 2)
    shape, band = classify(x3, w)
    assert shape["band_shape"] == "planar"
    assert shape["planar_band"]["azimuth_deg"] == pytest.approx(az, abs=3.0)
    assert shape["planar_band"]["inclination_deg"] == pytest.approx(incl, abs=1.0)
    assert band.inclination_deg == pytest.approx(incl, abs=1.0)
    a, i = math.radians(az), math.radians(incl)
    normal = [-math.sin(i) * math.cos(a), -math.sin(i) * math.sin(a), math.cos(i)]
    assert abs(np.dot(shape["planar_band"]["normal"], normal)) == pytest.approx(1.0, abs=2e-3)
    strips = shape["planar_band"]["across_strike"]
    assert len(strips) == 5
    assert [s["inclination_deg"] for s in strips] == pytest.approx([incl] * 5, abs=1.0)


def test_band_steeper_in_the_middle_shows_in_the_strips_across_its_strike():
    """A band z = 1 + s tan i(y) whose dip i falls from 50° on the axis's plane y = 0 to 35° at
    the lateral surface (s = x along the dip direction, y along the strike): each strip gives
    the band-weighted mean dip of its part, the middle one the steepest."""
    x3 = cloud()
    R = 0.5
    dip = np.radians(50.0 - 15.0 * (x3[:, 1] / R) ** 2)
    dist = (x3[:, 2] - 1.0) * np.cos(dip) - x3[:, 0] * np.sin(dip)
    w = np.exp(-(dist / 0.02) ** 2)
    strips = inclination_across_strike(x3, w, 0.0, bin_width=0.03, comm=MPI.COMM_WORLD)
    measured = [s["inclination_deg"] for s in strips]
    expected = []
    for s in strips:
        lo, hi = s["across_m"]
        sel = (x3[:, 1] >= lo) & (x3[:, 1] <= hi)
        expected.append(float(np.degrees(np.average(dip[sel], weights=w[sel]))))
    assert measured == pytest.approx(expected, abs=1.5)
    assert measured[2] - max(measured[0], measured[4]) > 5.0
    # a strip below the band rule's sharpness reports no line, the others keep theirs
    cut = sorted(s["sharpness"] for s in strips)[1]
    ruled = inclination_across_strike(x3, w, 0.0, bin_width=0.03, comm=MPI.COMM_WORLD,
                                      min_sharpness=cut)
    for s, r in zip(strips, ruled):
        assert r["sharpness"] == s["sharpness"]
        assert r["inclination_deg"] == (s["inclination_deg"] if s["sharpness"] >= cut else None)
    assert sum(r["inclination_deg"] is None for r in ruled) == 1


def test_diffuse_field_is_neither():
    x3 = cloud()
    shape, _ = classify(x3, 1.0 + 0.1 * np.random.default_rng(0).random(len(x3)))
    assert shape["band_shape"] == "diffuse"


def test_the_localization_index_of_uniform_flow_in_the_solid_is_near_one():
    """In 3D the measurement points carry the meridian's weight vq = volume/(2πr) (for the
    conical projection); the localization index and the onset state must weigh by volume.
    Uniform plastic flow over equal volumes then has the index 1, not the 1/r-weighted value,
    which near the axis grows with refinement and kept the index-based onset from firing."""
    import types

    from fenicsgran import localization
    from fenicsgran.problems.cylinder import Cylinder

    rng = np.random.default_rng(0)
    n = 4000
    r, phi = 0.5 * np.sqrt(rng.random(n)), 2 * np.pi * rng.random(n)   # uniform in the disc
    x3 = np.column_stack([r * np.cos(phi), r * np.sin(phi), 2 * rng.random(n)])
    volume = np.full(n, 1e-4)
    stand_in = types.SimpleNamespace(formulation="3d", x3q=x3, region=np.ones(n, bool),
                                     vq=volume / (2 * np.pi * r))
    weights = Cylinder.region_volumes(stand_in)
    assert weights == pytest.approx(volume, rel=1e-12)
    rate = np.ones(n)
    assert localization.localization_index(rate * weights) == pytest.approx(1.0, rel=1e-12)
    assert localization.localization_index(rate * stand_in.vq) > 2.0   # the meridian's weight


def test_a_layer_at_one_end_is_neither_cone_nor_plane():
    """Uniform plastic strain in the lowest quarter of the solid: both projections are sharp
    (above 3) but the strain does not fall off towards the base, so the zone is diffuse, not
    a cone of 90° or a plane of 0° (a 184k-dof run with the demo's seed at H = 3 m reported
    'conical, 89.2°' for such a layer before)."""
    x3 = cloud()
    shape, _ = classify(x3, (x3[:, 2] < 0.5).astype(float))
    assert min(shape["conical_sharpness"], shape["planar_band"]["sharpness"]) > 3.0
    assert not shape["conical_bounded"] and not shape["planar_band"]["bounded"]
    assert shape["band_shape"] == "diffuse"


def test_the_meridian_projection_of_a_uniform_field_has_no_contrast():
    """A 3D mesh spreads its points by volume, ∝ r in the meridian (r, z): with the points'
    volumes as the measure, a uniform field's meridian contrast is 1 in every direction
    (counting points instead gave 0.77 for a vertical trace, which lowered the conical
    sharpness of the cone of 15° below by about 9 %)."""
    x3 = cloud()
    vol = np.full(len(x3), 1.0 / len(x3))
    _, _, band = classify_band_3d(x3, vol, bin_width=0.03, min_sharpness=3.0,
                                  comm=MPI.COMM_WORLD, volume=vol)
    assert band.scores.min() == pytest.approx(1.0, abs=0.02)
    assert band.scores.max() == pytest.approx(1.0, abs=0.02)
    r, z = np.hypot(x3[:, 0], x3[:, 1]), x3[:, 2]
    dist = (z - 0.4) * math.sin(math.radians(15.0)) - r * math.cos(math.radians(15.0))
    shape, _, cone = classify_band_3d(x3, np.exp(-(dist / 0.03) ** 2) * vol, bin_width=0.03,
                                      min_sharpness=3.0, comm=MPI.COMM_WORLD, volume=vol)
    assert shape["band_shape"] == "conical" and shape["conical_sharpness"] > 8.5
    assert 90.0 - cone.inclination_deg == pytest.approx(15.0, abs=0.5)
