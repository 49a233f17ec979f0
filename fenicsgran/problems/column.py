"""Pieces shared by the 1D column problems (inclined plane, shear layer, Couette).

Every column tends to a steady state.  Each names the history-row quantities
that must stop changing (``steady_monitors``); the column is *steady* when the
relative change of each over the last quarter of the run is at most
``loading.steady_tolerance``.  With ``loading.until_steady`` the run goes on
past ``loading.duration`` (up to ``loading.max_duration``) until it is.
``results`` then carry ``steady`` (bool), ``steady_change`` (the largest
relative change, signed) and ``steady_criterion`` (the rule in words).
"""

from __future__ import annotations

import logging
from dataclasses import dataclass

import numpy as np

from fenicsgran.problems.base import SolidProblem
from fenicsgran.schema import MAX_STEPS, bounds, require

log = logging.getLogger(__name__)

DEFAULT_DENSITY = 1600.0
"""Density (kg/m³) of a column whose model declares none (the Nikolaevskii model)."""


@dataclass
class SteadyLoading:
    """``[loading]`` keys of every column: the steady-state criterion and the run until steady."""

    until_steady: bool = bounds(default=False,
                                doc="go on past loading.duration until steady (up to max_duration)")
    steady_tolerance: float = bounds(0.0, 1.0, lo_open=True, hi_open=True, default=0.005,
                                     doc="largest relative change of the monitored quantities over "
                                         "the last quarter of the run of a steady column")
    max_duration: float = bounds(0.0, lo_open=True, default=200.0,
                                 doc="s: where a run until steady stops if it never is",
                                 only_for={"until_steady": (True,)})

    def validate(self):
        """Require, when running until steady (else max_duration is not read), max_duration ≥
        duration and at most :data:`~fenicsgran.schema.MAX_STEPS` nominal steps to it."""
        if not self.until_steady:
            return
        require(self.max_duration >= self.duration,
                f"loading.max_duration = {self.max_duration!r} is below loading.duration = "
                f"{self.duration!r}")
        n = self.max_duration / (self.duration / self.steps)
        require(n <= MAX_STEPS,
                f"loading.max_duration = {self.max_duration!r} is {n:.3g} nominal steps of "
                f"loading.duration/steps = {self.duration / self.steps:g} s (at most "
                f"{MAX_STEPS:.0e})")


class ColumnProblem(SolidProblem):
    """Helpers of a column (stress-free start, no weak zone: the base defaults): nodal profiles,
    the steady-state criterion (module docstring)."""

    steady_monitors: tuple = ()
    """History-row keys whose relative change over the last quarter of the run decide steadiness."""

    def __init__(self, cfg, comm, material):
        super().__init__(cfg, comm, material)
        self._steady_track: list = []   # (t, [monitored values]) of every observed step

    def time_span(self):
        """(``duration``, or ``max_duration`` when running until steady; duration/``steps``), s."""
        ld = self.cfg.loading
        return (ld.max_duration if ld.until_steady else ld.duration), ld.duration / ld.steps

    def track_steady(self, t: float, row: dict) -> dict:
        """Record the monitored quantities of an observed row (call at the end of ``observe``)."""
        self._steady_track.append((t, [float(row[k]) for k in self.steady_monitors]))
        return row

    def steady_change(self) -> float | None:
        """The largest relative change (signed) of a monitored quantity over the last quarter of the
        run, or None before there is a quarter to compare with."""
        track = self._steady_track
        if not track:
            return None
        t, now = track[-1]
        earlier = [values for (s, values) in track if s <= 0.75 * t]
        if not earlier:
            return None
        changes = []
        for key, a, b in zip(self.steady_monitors, earlier[-1], now):
            scale = b if abs(b) >= self.steady_floor(key) else self.steady_floor(key)
            changes.append((b - a) / scale if scale != 0 else (0.0 if a == b else np.inf))
        return max(changes, key=abs) if changes else None

    def steady_floor(self, key: str) -> float:
        """The size of a monitored quantity below which its change is measured against this
        floor instead of its value (a speed at rest is round-off, and its relative change is
        noise); 0: none."""
        return 0.0

    def is_steady(self) -> bool:
        """Whether the last steady_change is within ``loading.steady_tolerance``."""
        change = self.steady_change()
        return change is not None and abs(change) <= self.cfg.loading.steady_tolerance

    def finished(self, sim):
        """With ``loading.until_steady``: stop once past ``duration`` and steady."""
        ld = self.cfg.loading
        if ld.until_steady and sim.t >= ld.duration * (1 - 1e-12) and self.is_steady():
            return (f"steady: {', '.join(self.steady_monitors)} changed by at most "
                    f"{abs(self.steady_change()):.2%} over the last quarter of the run")
        return None

    def steady_results(self, what: str) -> dict:
        """``steady``, ``steady_change``, ``steady_criterion``; warns (rank 0) when not steady."""
        change, steady = self.steady_change(), self.is_steady()
        tol = self.cfg.loading.steady_tolerance
        if self.comm.rank == 0 and not steady:
            remedy = ("it ran until loading.max_duration without becoming steady: raise "
                      "loading.max_duration" if self.cfg.loading.until_steady else
                      "lengthen loading.duration, or set loading.until_steady = true")
            log.warning("%s is not steady: it changed by %s over the last quarter of the run "
                        "(%s)", what, "?" if change is None else f"{change:.2%}", remedy)
        return {"steady": bool(steady), "steady_change": change,
                "steady_criterion": (f"relative change of {', '.join(self.steady_monitors)} over "
                                     f"the last quarter of the run at most {tol:g}")}

    def _density0(self):
        """Reference density of the model (kg/m³), or :data:`DEFAULT_DENSITY` without one."""
        return self.material.reference_density or DEFAULT_DENSITY

    def _velocity(self, sim):
        """v = (u − u_{n−1})/Δt of the step just taken (m/s, or rad/s) into self._v."""
        return sim.step_velocity(self._v.x.array)

    def _gather_sorted(self, *arrays):
        """Concatenate the ranks' owned arrays, sorted by the first (the same on all ranks)."""
        cat = [np.concatenate(self.comm.allgather(np.asarray(a))) for a in arrays]
        order = np.argsort(cat[0], kind="stable")
        return [c[order] for c in cat]

    @staticmethod
    def _crossing(x, values, level, rising):
        """First x at which ``values`` crosses ``level`` (linear interpolation), or None."""
        hit = np.nonzero(values >= level if rising else values <= level)[0]
        if hit.size == 0:
            return None
        i = int(hit[0])
        if i == 0:
            return float(x[0])
        x0, x1, f0, f1 = x[i - 1], x[i], values[i - 1], values[i]
        return float(x0 + (level - f0) * (x1 - x0) / (f1 - f0)) if f1 != f0 else float(x1)
