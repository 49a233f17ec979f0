"""A solver's PETSc options are its own: one that never solves does not hand its defaults to the
next solver of the same prefix as if the user had given them, and the user's stay the user's.

:class:`fenicsgran.solver.NonlinearSolver` puts its defaults (and ``solver.petsc_options``) into
PETSc's global options database and removes them after its first solve, because the
preconditioner's set-up reads some of them then.  Until 2026-12-23 a solver that was built and
never solved (a test's, or an unused fallback) left them there, and the next solver with the
prefix took them for the user's: MUMPS's ``ksp_type preonly`` became the Krylov type of an
``elastic_amg`` solver, which then stopped after one preconditioner application.
"""
import gc

import ufl
from dolfinx import fem, mesh
from mpi4py import MPI
from petsc4py import PETSc

from fenicsgran import compat
from fenicsgran.config import load_config
from fenicsgran.solver import PREFIX, NonlinearSolver

PRE = PREFIX + "optionstest_"


def elastic_solver(linear_solver, cfg):
    """A linear elastic unit square, clamped at x = 0 and pulled down by a body force."""
    domain = mesh.create_unit_square(MPI.COMM_WORLD, 4, 4)
    V = compat.vector_space(domain, 1)
    u, v, du = fem.Function(V), ufl.TestFunction(V), ufl.TrialFunction(V)
    eps = ufl.sym(ufl.grad(u))
    F = (ufl.inner(2 * eps + ufl.tr(eps) * ufl.Identity(2), ufl.sym(ufl.grad(v)))
         - ufl.inner(ufl.as_vector((0.0, -1.0)), v)) * ufl.dx
    J = ufl.derivative(F, u, du)
    facets = mesh.locate_entities_boundary(domain, 1, lambda x: x[0] < 1e-12)
    zero = fem.Function(V)
    bc = fem.dirichletbc(zero, fem.locate_dofs_topological(V, 1, facets))
    P = J if linear_solver == "elastic_amg" else None
    return u, NonlinearSolver(F, J, u, [bc], cfg, MPI.COMM_WORLD, linear_solver=linear_solver,
                              prefix=PRE, P_form=P)


def test_a_solver_that_never_solves_does_not_set_the_next_ones_options():
    cfg = load_config("biaxial").solver
    _, lu = elastic_solver("mumps", cfg)                   # built, never solved
    assert lu.snes.getKSP().getType() == "preonly"
    u, amg = elastic_solver("elastic_amg", cfg)            # the same prefix
    assert amg.snes.getKSP().getType() == "fgmres"         # its own default, not "preonly"
    del lu
    gc.collect()                                           # the first takes only its own along
    result = amg.solve()
    assert result.converged and result.iterations <= 4      # linear, inexact Krylov solves
    assert amg.snes.getKSP().getType() == "fgmres"
    assert amg.snes.getKSP().getIterationNumber() > 1      # a Krylov solve, not one PC apply
    opts = PETSc.Options()
    assert not [name for name in opts.getAll() if name.startswith(PRE)]   # nothing left behind


def test_an_option_the_next_solver_has_no_default_for_is_not_passed_on():
    """``lagged_lu`` sets ``snes_max_linear_solve_fail`` (1000), MUMPS has no such default: a
    MUMPS solver built after an unsolved ``lagged_lu`` one keeps PETSc's own limit (1)."""
    cfg = load_config("biaxial").solver
    _, lagged = elastic_solver("lagged_lu", cfg)
    assert lagged.snes.getMaxKSPFailures() == 1000
    _, lu = elastic_solver("mumps", cfg)
    assert lu.snes.getMaxKSPFailures() == 1
    lagged.discard_unread_options()
    lu.discard_unread_options()


def test_the_users_options_read_at_set_up_are_not_reported_as_typos():
    """Two solvers of one prefix with the same ``solver.petsc_options``, the second solving
    first: the first's options, read when it was built and placed again before its solve, are
    not "never used"; a misspelt one is, by both."""
    cfg = load_config("biaxial", overrides=["solver.petsc_options.snes_max_funcs=12345",
                                            "solver.petsc_options.snes_max_funcss=12345"]).solver
    _, first = elastic_solver("mumps", cfg)
    _, second = elastic_solver("mumps", cfg)
    assert second.solve().converged and first.solve().converged
    for solver in (first, second):
        assert solver.unused_options == [f"-{PRE}snes_max_funcss"]
        assert solver.snes.getMaxFunctionEvaluations() == 12345


def test_the_users_option_is_kept_beside_a_solver_that_never_solved():
    opts = PETSc.Options()
    opts[PRE + "ksp_type"] = "bcgs"                        # as from the command line
    try:
        cfg = load_config("biaxial").solver
        _, first = elastic_solver("elastic_amg", cfg)      # alive, never solved
        _, second = elastic_solver("elastic_amg", cfg)
        assert first.snes.getKSP().getType() == "bcgs"
        assert second.snes.getKSP().getType() == "bcgs"    # still the user's
        first.discard_unread_options()
        second.discard_unread_options()
        assert opts.getString(PRE + "ksp_type") == "bcgs"  # never removed by a solver
    finally:
        opts.delValue(PRE + "ksp_type")
