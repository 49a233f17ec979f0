"""Band measurement on synthetic fields.  Runs serially and under
``mpirun -n 2 python -m mpi4py -m pytest tests/unit/test_localization.py``:
every rank builds the same seeded point set and keeps a distinct share, and
the distributed answer must equal the serial (COMM_SELF) one."""

import numpy as np
import pytest
from mpi4py import MPI

from fenicsgran import localization as loc

COMM = MPI.COMM_WORLD
CENTRE = np.array([0.5, 1.0])  # of the 1 x 2 rectangle
BIN = 0.01


def _points(m=140, seed=7):
    """Scattered points in [0, 1] x [0, 2]: one uniform random point in each
    cell of an m x 2m grid (like quadrature points of a mesh of size 1/m)."""
    cells = np.stack(np.meshgrid(np.arange(m), np.arange(2 * m)), axis=-1).reshape(-1, 2)
    return (cells + np.random.default_rng(seed).random(cells.shape)) / m


def _ridge(x, direction_deg, through, width=0.02):
    t = np.radians(direction_deg)
    d = (x - through) @ np.array([-np.sin(t), np.cos(t)])
    return np.exp(-0.5 * (d / width) ** 2)


def _banded_field(direction_deg, conjugate_deg, seed=7):
    x = _points(seed=seed)
    rng = np.random.default_rng(seed + 1)
    w = (_ridge(x, direction_deg, CENTRE) + 0.5 * _ridge(x, conjugate_deg, CENTRE)
         + 0.1 * rng.random(len(x)))
    return x, w


def _share(*arrays, how="strided"):
    """This rank's distinct share of globally indexed arrays (union = all)."""
    n = len(arrays[0])
    if how == "strided":
        idx = np.arange(COMM.rank, n, COMM.size)
    else:  # everything on rank 0, nothing elsewhere
        idx = np.arange(n) if COMM.rank == 0 else np.arange(0)
    return [a[idx] for a in arrays]


def _assert_same(a, b):
    for f in ("inclination_deg", "direction_deg", "offset", "sharpness",
              "second_inclination_deg", "second_direction_deg", "second_offset",
              "second_sharpness"):
        va, vb = getattr(a, f), getattr(b, f)
        assert (va is None) == (vb is None), f
        if va is not None:
            assert va == pytest.approx(vb, rel=1e-9, abs=1e-9), f
    assert a.bounded == b.bounded
    np.testing.assert_allclose(a.scores, b.scores, rtol=1e-9)


@pytest.mark.parametrize("direction", [52.3, 180.0 - 57.1])
def test_inclination_and_conjugate_family_recovered(direction):
    conjugate = 180.0 - direction  # mirror about the least compressive x axis
    x, w = _banded_field(direction, conjugate)
    xl, wl = _share(x, w)
    m = loc.measure_band(xl, wl, bin_width=BIN, comm=COMM, least_compressive=0.0)
    expected = min(direction, 180.0 - direction)
    assert m.inclination_deg == pytest.approx(expected, abs=0.3)
    assert m.direction_deg == pytest.approx(direction, abs=0.3)
    assert m.offset == pytest.approx(CENTRE @ [-np.sin(np.radians(direction)),
                                               np.cos(np.radians(direction))], abs=BIN)
    assert m.sharpness > 3.0
    assert m.has_second_family
    assert m.second_direction_deg == pytest.approx(conjugate, abs=0.3)
    assert m.second_inclination_deg == pytest.approx(expected, abs=0.3)
    assert 1.0 < m.second_sharpness < m.sharpness
    assert (m.angles_deg.shape == m.scores.shape and m.angles_deg[0] == 0.0
            and m.angles_deg[-1] < 180.0)


def test_least_compressive_direction_as_vector_or_angle():
    # least compressive along y: a band at 57.1 deg to y has direction 90 + 57.1
    x, w = _banded_field(147.1, 32.9)
    xl, wl = _share(x, w)
    m_vec = loc.measure_band(xl, wl, bin_width=BIN, comm=COMM, least_compressive=(0.0, -1.0))
    m_ang = loc.measure_band(xl, wl, bin_width=BIN, comm=COMM, least_compressive=90.0)
    assert m_vec.inclination_deg == pytest.approx(57.1, abs=0.3)
    assert m_ang.inclination_deg == pytest.approx(m_vec.inclination_deg)
    assert m_vec.second_inclination_deg == pytest.approx(57.1, abs=0.3)


def test_single_band_has_no_second_family():
    x = _points()
    w = _ridge(x, 52.3, CENTRE) + 0.1 * np.random.default_rng(3).random(len(x))
    xl, wl = _share(x, w)
    m = loc.measure_band(xl, wl, bin_width=BIN, comm=COMM)
    assert m.inclination_deg == pytest.approx(52.3, abs=0.3)
    assert not m.has_second_family
    assert m.second_inclination_deg is None and not loc.band_mask(xl, m, 0.05, family=2).any()


def test_field_without_band_has_low_sharpness():
    x = _points()
    w = 1.0 + 0.3 * np.random.default_rng(5).random(len(x))
    xl, wl = _share(x, w)
    m = loc.measure_band(xl, wl, bin_width=BIN, comm=COMM)
    assert m.sharpness < 1.05
    assert loc.localization_index(wl, comm=COMM) < 1.05


@pytest.mark.parametrize("depth", [0.4, 0.7])
def test_a_layer_along_an_edge_is_sharp_but_not_a_band(depth):
    """Uniform plastic strain in the bottom ``depth`` of the 1 × 2 specimen (a layer squeezed
    out under a smooth platen) is sharp by the contrast of the histograms (about 1/f for a
    layer in a fraction f of the region: 4.95 and 2.85 here), but its weight does not fall off
    towards the edge: not bounded, so no band."""
    x = _points()
    w = (x[:, 1] < depth).astype(float)
    xl, wl = _share(x, w)
    m = loc.measure_band(xl, wl, bin_width=BIN, comm=COMM)
    assert m.sharpness > 2.5 and not m.bounded
    ridge = loc.measure_band(*_share(x, _ridge(x, 52.3, CENTRE)), bin_width=BIN, comm=COMM)
    assert ridge.bounded and ridge.is_band(3.0)


def test_local_histograms_add_up_over_chunks():
    """Two chunks with the same global frame sum to the one-chunk histogram."""
    x, w = _banded_field(52.3, 127.7)
    centre, radius = loc.global_frame(x, comm=MPI.COMM_SELF)
    dirs = np.array([0.0, 30.0, 52.3, 127.7, 179.9])
    whole = loc.local_projection_histograms(x, w, dirs, centre, radius, BIN)
    half = len(x) // 3
    parts = sum(loc.local_projection_histograms(x[s], w[s], dirs, centre, radius, BIN)
                for s in (slice(0, half), slice(half, None)))
    np.testing.assert_allclose(parts, whole, rtol=1e-12, atol=1e-12)
    assert whole.sum(axis=1) == pytest.approx(np.full(len(dirs), w.sum()))
    empty = loc.local_projection_histograms(np.zeros((0, 2)), np.zeros(0), dirs, centre, radius,
                                            BIN)
    assert empty.shape == whole.shape and not empty.any()
    c = loc.concentration(whole)
    assert np.argmax(c) == 2 and np.all((c > 0) & (c <= 1))


@pytest.mark.parametrize("how", ["strided", "one_rank"])
def test_distributed_answer_equals_serial(how):
    x, w = _banded_field(57.1, 122.9)
    serial = loc.measure_band(x, w, bin_width=BIN, comm=MPI.COMM_SELF)
    xl, wl = _share(x, w, how=how)
    parallel = loc.measure_band(xl, wl, bin_width=BIN, comm=COMM)
    _assert_same(parallel, serial)
    assert loc.localization_index(wl, comm=COMM) == pytest.approx(
        loc.localization_index(w, comm=MPI.COMM_SELF))
    assert COMM.allreduce(int(loc.band_mask(xl, parallel,
                                            0.03).sum())) == int(loc.band_mask(x, serial,
                                                                               0.03).sum())


@pytest.mark.parametrize("direction", [52.3, 0.05, 179.95, 90.0])
def test_band_mask_selects_the_band(direction):
    x = _points()
    w = _ridge(x, direction, CENTRE + [0.0, 0.3], width=0.01)
    m = loc.measure_band(x, w, bin_width=BIN, comm=MPI.COMM_SELF)
    assert loc.inclination_to(m.direction_deg, direction) < 0.3 and 0.0 <= m.direction_deg < 180.0
    mask = loc.band_mask(x, m, 0.03)
    t = np.radians(direction)
    d = np.abs((x - CENTRE - [0.0, 0.3]) @ [-np.sin(t), np.cos(t)])
    assert np.all(d[mask] < 0.03 + 0.01)  # within the half width (+ angle/offset error)
    assert np.all(mask[d < 0.03 - 0.005])
    assert w[mask].sum() > 0.99 * w.sum()


def test_localization_index():
    one = MPI.COMM_SELF
    assert loc.localization_index(np.ones(100), comm=one) == pytest.approx(1.0)
    w = np.zeros(100)
    w[:10] = 3.0
    assert loc.localization_index(w, comm=one) == pytest.approx(10.0)
    assert loc.localization_index(np.zeros(5), comm=one) == 0.0
    x = _points()
    assert loc.localization_index(_ridge(x, 52.3, CENTRE), comm=one) > 10.0


def test_inclination_conversion():
    assert loc.inclination_to(52.3, 0.0) == pytest.approx(52.3)
    assert loc.inclination_to(127.7, 0.0) == pytest.approx(52.3)
    assert loc.inclination_to(10.0, 90.0) == pytest.approx(80.0)
    assert loc.inclination_to(179.0, 1.0) == pytest.approx(2.0)


def test_bad_input_raises():
    x = _points(m=10)
    n = len(x)
    with pytest.raises(ValueError):
        loc.measure_band(x, np.zeros(n), bin_width=BIN, comm=MPI.COMM_SELF)
    with pytest.raises(ValueError):
        loc.measure_band(x, -np.ones(n), bin_width=BIN, comm=MPI.COMM_SELF)
    with pytest.raises(ValueError):
        loc.measure_band(x, np.ones(n - 1), bin_width=BIN, comm=MPI.COMM_SELF)
    with pytest.raises(ValueError):
        loc.measure_band(x, np.ones(n), bin_width=0.0, comm=MPI.COMM_SELF)
    with pytest.raises(ValueError):
        loc.measure_band(np.zeros((0, 2)), np.zeros(0), bin_width=BIN, comm=MPI.COMM_SELF)
    with pytest.raises(ValueError):
        loc.measure_band(x, np.ones(n), bin_width=BIN, comm=MPI.COMM_SELF,
                         least_compressive=(0.0, 0.0))
