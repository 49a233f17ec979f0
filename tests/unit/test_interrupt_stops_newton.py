"""A signal stops a Newton solve at the next iteration, not at ``snes_max_it``.

The monitor of :class:`fenicsgran.solver.NonlinearSolver` is attached to a SNES whose Newton
iteration contracts slowly on purpose (a Jacobian ten times too stiff: the residual falls by
0.9 an iteration, so the solve would need about 200 iterations to its tolerance).
"""
import signal
import types

from mpi4py import MPI
from petsc4py import PETSc

from fenicsgran import interrupt
from fenicsgran.solver import NonlinearSolver


def slow_newton(monitor, max_it=100):
    snes = PETSc.SNES().create(PETSc.COMM_SELF)
    b = PETSc.Vec().createSeq(1)
    x = b.duplicate()
    A = PETSc.Mat().createDense((1, 1), comm=PETSc.COMM_SELF)
    A.setUp()

    def residual(snes, x, f):
        f[0] = x[0]
        f.assemble()

    def jacobian(snes, x, J, P):
        J[0, 0] = 10.0
        J.assemble()

    snes.setFunction(residual, b)
    snes.setJacobian(jacobian, A)
    snes.setMonitor(monitor)
    snes.setType("newtonls")
    snes.getKSP().setType("preonly")
    snes.getKSP().getPC().setType("lu")
    snes.setTolerances(rtol=1e-9, atol=0.0, stol=0.0, max_it=max_it)
    x[0] = 1.0
    return snes, x


def test_a_signal_stops_the_newton_solve_at_the_next_iteration(monkeypatch):
    monkeypatch.setattr(interrupt, "_received", [])
    owner = types.SimpleNamespace(comm=MPI.COMM_SELF, interrupted=0)
    seen = []

    def monitor(snes, its, fnorm):
        seen.append(its)
        if its == 3:
            interrupt._received.append(signal.SIGTERM)   # arrives during iteration 3
        NonlinearSolver._monitor(owner, snes, its, fnorm)

    snes, x = slow_newton(monitor)
    snes.solve(None, x)
    assert owner.interrupted == signal.SIGTERM
    assert snes.getIterationNumber() == 3 and seen == [0, 1, 2, 3]
    assert snes.getConvergedReason() < 0                  # not taken as converged


def test_without_a_signal_the_slow_solve_runs_on():
    """The stand-in is slow indeed: unsignalled, it needs its ~200 iterations."""
    owner = types.SimpleNamespace(comm=MPI.COMM_SELF, interrupted=0)
    snes, x = slow_newton(lambda snes, its, fnorm: NonlinearSolver._monitor(owner, snes, its,
                                                                            fnorm), max_it=300)
    snes.solve(None, x)
    assert owner.interrupted == 0 and snes.getConvergedReason() > 0
    assert snes.getIterationNumber() > 150
