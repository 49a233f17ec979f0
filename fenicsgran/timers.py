"""Wall-time totals of a run's named phases: the ``timings`` of ``summary.json`` and the
benchmarks' break-down (Newton solves, assemblies, state commit, observables, field output).

The totals are this package's own (``time.perf_counter``), not ``dolfinx.common.Timer``'s:
dolfinx 0.9 reports a region's total in steps of 10 ms, so the short phases of a small run
(a state commit of a few milliseconds) read 0 there.  Totals run on over the runs of one
process; a run reports the difference from its start.
"""

from __future__ import annotations

import time
from contextlib import contextmanager

_totals: dict = {}
"""name -> [calls, seconds] of every region that ran in this process."""


@contextmanager
def region(name: str):
    """Time the enclosed block under ``name`` (added to that region's total, also when the
    block raises)."""
    start = time.perf_counter()
    try:
        yield
    finally:
        entry = _totals.setdefault(name, [0, 0.0])
        entry[0] += 1
        entry[1] += time.perf_counter() - start


def total(name: str) -> tuple:
    """(calls, total wall time in s) of a region in this process; (0, 0.0) if it never ran."""
    calls, seconds = _totals.get(name, (0, 0.0))
    return int(calls), float(seconds)
