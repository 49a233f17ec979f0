"""Clean ends of interrupted runs: SIGTERM, SIGINT, SIGUSR1 and SIGUSR2 become a collective,
orderly stop.

A scheduler's time limit sends SIGTERM, Ctrl-C SIGINT; a signal may also reach one rank only.
``mpirun`` turns a SIGTERM or SIGINT of its own into SIGTERM to every rank followed by SIGKILL:
1 s later with Open MPI 4 (Debian 12), 0.25 s with Open MPI 5 (Debian 13), which is too short
for a large run to finish its Newton iteration.  SIGUSR1 and SIGUSR2 sent to ``mpirun`` are
forwarded to every rank and nothing follows them, so they stop any run in order (Slurm's
``--signal=USR1@120`` sends one before the time limit).  The
handler only records the signal; the drivers ask :func:`requested` at points
where every rank is — after each step and after each Newton iteration (the
SNES monitor) — so all ranks agree on stopping through one ``allreduce`` and
no rank is left waiting in a collective.  The run then writes its fields and
``summary.json`` (``converged: false``, ``stop_reason: "interrupted by
SIGTERM"``) and the command exits with 128 + the signal number.  A second
Ctrl-C while stopping raises KeyboardInterrupt at once.
"""

from __future__ import annotations

import signal

_received: list = []
"""Signal numbers received since :func:`install` (the first one decides)."""


def _handler(signum, frame):
    if _received and signum == signal.SIGINT:
        raise KeyboardInterrupt  # a second Ctrl-C: stop now
    _received.append(signum)


STOP_SIGNALS = (signal.SIGTERM, signal.SIGINT, signal.SIGUSR1, signal.SIGUSR2)
"""The signals that stop a run in order."""


def install() -> None:
    """Handle the :data:`STOP_SIGNALS` by recording them (main thread only)."""
    _received.clear()
    for sig in STOP_SIGNALS:
        signal.signal(sig, _handler)


def uninstall() -> None:
    """Restore the default handlers (SIGINT back to KeyboardInterrupt)."""
    for sig in STOP_SIGNALS:
        signal.signal(sig, signal.SIG_DFL)
    signal.signal(signal.SIGINT, signal.default_int_handler)


def local() -> int:
    """The first signal this rank received, or 0."""
    return _received[0] if _received else 0


def requested(comm) -> int:
    """The signal any rank received (0: none) — collective: every rank must call it."""
    return comm.allreduce(local(), op=_max_op())


def describe(signum: int) -> str:
    """``"interrupted by SIGTERM"`` for a signal number."""
    try:
        name = signal.Signals(signum).name
    except ValueError:
        name = f"signal {signum}"
    return f"interrupted by {name}"


def _max_op():
    from mpi4py import MPI

    return MPI.MAX
