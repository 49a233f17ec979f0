"""The driver interface: what :func:`fenicsgran.run.execute`, the writer and the CLI rely on.

A driver turns a problem and its material into forms, solves them step by
step (pseudo-time steps of a quasi-static or dynamic run, or the
continuation steps towards a steady state) and exposes the fields of the
state for output.  Two implement it:

* ``solid`` — :class:`fenicsgran.simulation.Simulation`: Lagrangian
  displacement, quadrature-point history, small or finite strain;
* ``flow`` — the Eulerian velocity–pressure driver of the developed flow.

Nothing outside a driver assumes a displacement field: the writer asks
:meth:`Driver.nodal_fields` for the nodal fields and reads the cell fields
from :attr:`Driver.qp` by the names in :attr:`Driver.field_names`.
"""

from __future__ import annotations

import abc
from dataclasses import dataclass


@dataclass
class RunStats:
    """What a run reports to the summary (collective values, the same on every rank)."""

    steps: int
    newton_iterations: int
    converged: bool
    wall_time_s: float
    final_time: float
    stop_reason: str | None
    interrupted: int = 0
    """The signal (SIGTERM, SIGINT) that ended the run early, 0 if none."""


class Driver(abc.ABC):
    """Base of the drivers (see the module docstring).

    Attributes every driver sets in its constructor: ``cfg``, ``problem``,
    ``comm``, ``material``, ``mesh``, ``qp`` (a
    :class:`~fenicsgran.quadrature.QuadratureData` holding the output fields),
    ``field_names`` (the names in ``qp`` written as cell averages), ``n_dofs``
    (global), ``linear_solver`` (its name), and the counters ``t`` (s),
    ``step_count``, ``total_newton``, ``stop_reason`` and ``interrupted``.
    """

    @abc.abstractmethod
    def run(self, writer=None) -> RunStats:
        """Run to the end (collective); writes history rows and fields through ``writer``."""

    def run_stats(self, converged: bool, start: float) -> RunStats:
        """The :class:`RunStats` of a run that began at ``time.perf_counter() == start``."""
        import time

        return RunStats(
            steps=self.step_count,
            newton_iterations=self.total_newton,
            converged=converged,
            wall_time_s=time.perf_counter() - start,
            final_time=self.t,
            stop_reason=self.stop_reason,
            interrupted=self.interrupted,
        )

    def unused_options(self) -> list:
        """PETSc options of the run's configuration that the solver never read (typos)."""
        return []

    @abc.abstractmethod
    def nodal_fields(self) -> list:
        """The nodal ``fem.Function`` s to write now (each written at degree 1, by its name)."""
