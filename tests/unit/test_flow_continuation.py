"""The steady flow driver's continuation on stand-ins: the pseudo-time steps
(``SteadyFlow.pseudo_time``, whose "solves" here advance a counter: which solves are tried, and
from which state), the retry ratio of a failed step, and the hopper's stagnant-wall rule."""
import types

import numpy as np

from fenicsgran.flow import SteadyFlow
from fenicsgran.problems.hopper_flow import HopperFlowLoading


def stand_in(steady_converges):
    """An object with what ``pseudo_time`` uses.  A pseudo-time solve (1/Δt > 0) converges and
    moves the state by one; the steady solve (1/Δt = 0) converges or not, and on failure leaves
    a garbage state behind, as a diverged Newton solve does."""
    flow = types.SimpleNamespace(
        cfg=types.SimpleNamespace(loading=HopperFlowLoading(),
                                  solver=types.SimpleNamespace(easy_iterations=6)),
        inverse_dt=types.SimpleNamespace(value=0.0),
        w=types.SimpleNamespace(x=types.SimpleNamespace(array=np.zeros(2))),
        w_n=types.SimpleNamespace(x=types.SimpleNamespace(array=np.zeros(2))),
        solver=types.SimpleNamespace(interrupted=0),
        solves=[],
    )

    def solve(max_it=None):
        if flow.inverse_dt.value == 0.0:
            flow.solves.append(("steady", float(flow.w.x.array[0])))
            if steady_converges:
                return True, 4
            flow.w.x.array[:] = 1e9
            return False, 50
        flow.w.x.array[:] += 1.0
        flow.solves.append((1.0 / flow.inverse_dt.value, float(flow.w.x.array[0])))
        return True, 3

    flow._solve = solve
    return flow


def test_a_short_fall_back_tries_the_steady_solve_after_its_last_step():
    """The continuation's fall-back: 3 steps from Δt = 1 s reach 4 s, below the 10 s from which
    the steady solve is tried; it is then tried once after the last step."""
    lc = HopperFlowLoading()
    flow = stand_in(steady_converges=True)
    ok, its = SteadyFlow.pseudo_time(flow, lc.pseudo_time_restart, lc.pseudo_time_fallback_steps)
    assert ok and its == 3 * 3 + 4
    assert flow.solves == [(1.0, 1.0), (2.0, 2.0), (4.0, 3.0), ("steady", 3.0)]
    assert flow.inverse_dt.value == 0.0


def test_a_failed_steady_solve_goes_on_from_the_converged_pseudo_time_step():
    """When the steady solve fails, the next pseudo-time step starts from the state the last one
    reached (not from the one before it): the state keeps advancing between the attempts."""
    flow = stand_in(steady_converges=False)
    ok, _ = SteadyFlow.pseudo_time(flow, 10.0, 4)
    assert not ok
    assert flow.solves == [(10.0, 1.0), ("steady", 1.0), (10.0, 2.0), ("steady", 2.0),
                           (10.0, 3.0), ("steady", 3.0), (10.0, 4.0), ("steady", 4.0)]
    assert flow.inverse_dt.value == 0.0


def test_a_failed_step_is_retried_smaller_also_when_it_was_clamped_at_the_target():
    from fenicsgran.flow import retry_ratio

    targets = (0.01, 0.1)
    # the usual case: √ratio, whatever a clamped viscosity does
    assert retry_ratio(0.5, (0.346, 0.11), (0.173, 0.1), targets) == np.sqrt(0.5)
    assert retry_ratio(0.707, (0.346, 0.11), (0.245, 0.1), targets) == np.sqrt(0.707)
    # δ 0.012 → 0.01 (clamped) failed at ratio ½: √½ would clamp to 0.01 again
    r = retry_ratio(0.5, (0.012, 0.1), (0.01, 0.1), targets)
    assert r == np.sqrt(0.01 / 0.012)
    assert 0.012 * r > 0.01   # a step short of the target, not the failed one
    # both clamped, and again at √½: the larger own ratio decides, both next steps are smaller
    r = retry_ratio(0.5, (0.011, 0.12), (0.01, 0.1), targets)
    assert r == np.sqrt(0.01 / 0.011) and 0.011 * r > 0.01 and 0.12 * r > 0.1
    # clamped in δ only at √½ while η moves less: a new step, √½ stays
    assert retry_ratio(0.5, (0.011, 0.15), (0.01, 0.1), targets) == np.sqrt(0.5)


def test_wall_samples_outside_the_mesh_count_neither_as_stagnant_nor_as_moving():
    """The converging wall's dead fraction over the samples that lie in the mesh: 2 stagnant of
    the 4 inside, two NaN samples (beyond the axis next to a narrow outlet) left out."""
    from mpi4py import MPI

    from fenicsgran.problems.hopper_flow import HopperFlow

    problem = types.SimpleNamespace(cfg=types.SimpleNamespace(loading=HopperFlowLoading()),
                                    comm=MPI.COMM_SELF, _weight=lambda: None,
                                    volume_rate=lambda: 1.0, _outlet_area=lambda: 1.0,
                                    cross_section_area=lambda y: np.ones_like(y))
    flow = types.SimpleNamespace(qp=types.SimpleNamespace(
        point_volumes=lambda weight: np.ones(3), owned=lambda name: np.zeros((3, 1))))
    y = np.array([0.0, 0.01, 0.1, 0.2, 0.3, 0.4])
    speed = np.array([np.nan, np.nan, 0.5, 0.005, 0.002, 0.4])   # m/s; stagnant below 0.01
    out = HopperFlow.stagnation(problem, flow, {"hopper": (y, speed)})
    assert out["hopper_wall_dead_fraction"] == 0.5
    assert out["hopper_wall_dead_heights"] == [0.2, 0.3]
    assert out["dead_zone_fraction"] == 0.0
