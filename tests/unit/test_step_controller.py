"""The adaptive step of the solid driver (``fenicsgran.solver.StepController``)."""
import pytest

from fenicsgran.solver import StepController


def test_a_failed_step_shortened_to_the_end_is_cut_from_its_own_size():
    """0.3 s left with a controller step of 1 s: the tried step is the 0.3 s remainder, and each
    failure halves that (not the controller's 1 s, which would give 0.3 s again)."""
    ctrl = StepController(dt0=1.0, dt_min=1e-3, dt_max=1.0, grow=1.5, cut=0.5, easy_its=5)
    tried = []
    for _ in range(4):
        dt = ctrl.next_dt(9.7, 10.0)
        tried.append(dt)
        assert ctrl.rejected(dt)
    assert tried == pytest.approx([0.3, 0.15, 0.075, 0.0375])


def test_the_last_step_never_exceeds_the_largest_step():
    """A remainder of 1.2 steps is merged into one step when that stays within ``dt_max`` (the
    Perzyna stability bound travels in it), else split into two equal steps."""
    bounded = StepController(dt0=1.0, dt_min=1e-3, dt_max=1.0, grow=1.5, cut=0.5, easy_its=5)
    assert bounded.next_dt(0.0, 1.2) == pytest.approx(0.6)
    free = StepController(dt0=1.0, dt_min=1e-3, dt_max=2.0, grow=1.5, cut=0.5, easy_its=5)
    assert free.next_dt(0.0, 1.2) == pytest.approx(1.2)
    assert free.next_dt(0.0, 5.0) == pytest.approx(1.0)   # far from the end: the step itself


def test_minimum_step_ends_the_cuts():
    ctrl = StepController(dt0=1.0, dt_min=0.2, dt_max=1.0, grow=1.5, cut=0.5, easy_its=5)
    assert ctrl.rejected(1.0) and ctrl.rejected(0.5)     # 0.5, 0.25
    assert not ctrl.rejected(0.25)                       # 0.125 < 0.2


def test_a_step_below_the_time_resolution_is_refused():
    """A step that does not move t (t + dt == t, e.g. a discharge step of 1e-17 s at t = 1.5 s)
    would repeat forever; the controller raises instead (a run accepted 14,025 such steps in
    29 s before)."""
    c = StepController(1e-17, 1e-20, 1e-17, 1.5, 0.5, 5)
    with pytest.raises(RuntimeError, match="does not advance"):
        c.next_dt(1.5, 3.0)
    assert c.next_dt(0.0, 3.0) == pytest.approx(1e-17)


@pytest.mark.parametrize("cut", [0.85, 0.9, 0.95])
def test_a_mild_cut_never_retries_the_step_that_failed(cut):
    """With ``dt_cut`` > 0.8 the cut step of a failed last step leaves less than a quarter
    step, and the sliver rule used to stretch it back to the remainder: the very step that had
    failed was tried again (twice for 0.9).  Every retry must be shorter than the failure, and
    an accepted step lifts the limit again."""
    ctrl = StepController(dt0=1.0, dt_min=1e-6, dt_max=1.0, grow=1.5, cut=cut, easy_its=5)
    failed = ctrl.next_dt(0.0, 1.0)
    assert failed == pytest.approx(1.0)
    for _ in range(6):
        assert ctrl.rejected(failed)
        retry = ctrl.next_dt(0.0, 1.0)
        assert retry < failed * (1 - 1e-9)
        failed = retry
    ctrl.accepted(iterations=2)
    assert ctrl.failed_dt is None


class _Perzyna:
    """A material whose stable step binds (the rule's words only matter for the message)."""

    stable_step_rule = "η/Δt ≥ 2α h_s: raise material.viscosity"


def test_an_endless_stable_step_is_refused_and_a_long_one_announced(caplog):
    """A Perzyna bound of 1e-10 s over a 30 s test is 3e11 steps: refused at the start, naming
    the material's rule, where the run used to take 18 steps and stop with "the step fell below
    the minimum".  1.5e6 steps are allowed, with a warning; a bound above the nominal step is
    silent."""
    import logging

    from fenicsgran.schema import ConfigError
    from fenicsgran.simulation import check_stable_step

    with pytest.raises(ConfigError, match=r"stable step is 1e-10 s \(η/Δt .*3e\+11 steps"):
        check_stable_step(30.0, 0.25, 1e-10, _Perzyna())
    with caplog.at_level(logging.WARNING, logger="fenicsgran.simulation"):
        assert check_stable_step(30.0, 0.25, 2e-5, _Perzyna()) == 1_500_000
        assert "at least 1.5e+06 steps" in caplog.text
        caplog.clear()
        assert check_stable_step(30.0, 0.25, 0.25, _Perzyna()) == 120
        assert caplog.text == ""
