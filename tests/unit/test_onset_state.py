"""The band's onset state (μ, β, N, h) behind the Rudnicki–Rice prediction of `biaxial` and
`cylinder`: which points it averages, and the case of an onset taken at a peak that the seed
alone set (nothing in the measurement region flows; a 3D run once ended in a traceback there)."""
import numpy as np
import pytest
from mpi4py import MPI

from fenicsgran import analytic
from fenicsgran.problems.biaxial import onset_state

SQ3 = np.sqrt(3.0)
# axisymmetric compression (axial −3, lateral −1 Pa): N = +1/√3; plane-strain-like: N = 0
TRIAXIAL = np.diag([-1.0, -1.0, -3.0])
PLANE = np.diag([-1.0, -2.0, -3.0])


def _snapshot(rate):
    """Four points: 0 and 1 in the band (μ 0.5 and 0.7), 2 and 3 outside (μ 0.1 and 0.3)."""
    return {"stress": np.array([TRIAXIAL, PLANE, PLANE, PLANE]),
            "friction": np.array([0.5, 0.7, 0.1, 0.3]),
            "dilatancy": np.array([-0.2, -0.4, 0.0, 0.1]),
            "rate": np.asarray(rate, dtype=float),
            "hardening": np.array([-2e6, -4e6, 0.0, 0.0])}


IN_BAND = np.array([True, True, False, False])
VOLUME = np.array([1.0, 2.0, 1.0, 1.0])


def test_the_stress_states_of_the_fixture():
    assert analytic.stress_state_parameter(TRIAXIAL) == pytest.approx(1 / SQ3)
    assert analytic.stress_state_parameter(PLANE) == pytest.approx(0.0, abs=1e-12)


def test_band_points_weighted_by_plastic_rate_and_volume():
    mu, beta, N, rule, h = onset_state(_snapshot([1.0, 3.0, 5.0, 5.0]), VOLUME, IN_BAND,
                                       MPI.COMM_SELF)
    w = np.array([1.0 * 1.0, 3.0 * 2.0])   # rate × volume of the band's points
    assert rule == "plastic rate in the band"
    assert mu == pytest.approx((w @ [0.5, 0.7]) / w.sum())
    assert beta == pytest.approx((w @ [-0.2, -0.4]) / w.sum())
    assert N == pytest.approx(w[0] / w.sum() / SQ3)
    assert h == pytest.approx((w @ [-2e6, -4e6]) / w.sum())


def test_a_model_without_a_plastic_modulus_has_none():
    snap = _snapshot([1.0, 3.0, 5.0, 5.0])
    snap["hardening"] = None
    state = onset_state(snap, VOLUME, IN_BAND, MPI.COMM_SELF)
    assert state.hardening_modulus is None
    assert state.friction == pytest.approx((0.5 + 6 * 0.7) / 7)


def test_the_region_when_the_band_does_not_flow_at_onset():
    mu, _, N, rule, h = onset_state(_snapshot([0.0, 0.0, 1.0, 3.0]), VOLUME, IN_BAND,
                                    MPI.COMM_SELF)
    assert rule == "plastic rate in the region"
    assert mu == pytest.approx((0.1 + 3 * 0.3) / 4)
    assert N == pytest.approx(0.0, abs=1e-12)
    assert h == 0.0


def test_the_band_by_volume_when_nothing_flows_at_onset():
    mu, beta, N, rule, _ = onset_state(_snapshot([0.0, 0.0, 0.0, 0.0]), VOLUME, IN_BAND,
                                       MPI.COMM_SELF)
    assert rule == "volume in the band"
    assert np.isfinite([mu, beta, N]).all()
    assert mu == pytest.approx((0.5 + 2 * 0.7) / 3)
    assert beta == pytest.approx((-0.2 - 2 * 0.4) / 3)
    assert N == pytest.approx(1 / 3 / SQ3)


def test_an_empty_band_without_flow_is_an_error_not_nan():
    with pytest.raises(ValueError, match="holds no quadrature point"):
        onset_state(_snapshot([0.0] * 4), VOLUME, np.zeros(4, bool), MPI.COMM_SELF)


def test_a_point_without_deviatoric_stress_is_left_out_of_the_average_of_N():
    """N = s_II/√J2 is undefined where J2 = 0 (an isotropic stress); such a point counts in μ
    and β but not in N, which stays finite (a NaN N stopped the run in its prediction)."""
    snap = _snapshot([1.0, 3.0, 5.0, 5.0])
    snap["stress"][1] = -2.0 * np.eye(3)
    mu, _, N, rule, _ = onset_state(snap, VOLUME, IN_BAND, MPI.COMM_SELF)
    assert rule == "plastic rate in the band"
    assert N == pytest.approx(1 / SQ3)                 # the one band point with a deviator
    assert mu == pytest.approx((1 * 0.5 + 6 * 0.7) / 7)
