"""Thin PETSc SNES wrapper and the adaptive step controller.

No Newton loop is written here: SNES (``newtonls`` with a line search) does
the iterations; this module assembles the residual and the consistent tangent
for it, applies the Dirichlet conditions in Newton form and chooses the linear
solver and the storage of the tangent (nodal blocks, PETSc BAIJ, for a vector unknown
unless the solver needs AIJ: :data:`BLOCK_STORAGE_SOLVERS`; unassembled, PETSc MATIS, for
``elastic_amg`` on more than one rank: :func:`uses_unassembled_jacobian`).  Every PETSc
option can be given under the prefix ``fenicsgran_``
(e.g. ``-fenicsgran_snes_monitor``, ``-fenicsgran_snes_test_jacobian``) or
through ``solver.petsc_options`` in the config.  Named timers:
``fenicsgran: residual assembly``, ``fenicsgran: Jacobian assembly`` (of it, ``fenicsgran:
Jacobian cell kernels`` is dolfinx's ``assemble_matrix``: kernels, insertion and the flush of
the rows other ranks own, before the final assembly) and, for
``elastic_amg``, the one-off ``fenicsgran: preconditioner assembly``
(``dolfinx.common.timing``; the residual one includes the ``before_assembly``
hooks, e.g. the re-linearized Hencky strain).
"""

from __future__ import annotations

import itertools
import logging
import math
from dataclasses import dataclass

import numpy as np
from petsc4py import PETSc
from dolfinx import fem
import dolfinx.fem.petsc  # noqa: F401

from fenicsgran import compat, environment, interrupt, timers
from fenicsgran.schema import ConfigError

log = logging.getLogger(__name__)
PREFIX = "fenicsgran_"

_PLACED_BY: dict = {}
"""PETSc option name (with its prefix) → (token, prefix) of the :class:`NonlinearSolver` that
put it in the global database as a default or from ``solver.petsc_options``.  An option of this
process's database that is not listed here came from the user (the command line): a solver's
default never overrides it.  One that is listed belongs to an earlier solver that has not yet
solved (its options stay until its first solve, where GAMG reads ``mg_levels_*``): a later
solver of the same prefix replaces it with its own default, or removes it if it has none,
instead of taking it as the user's."""

_SOLVER_TOKENS = itertools.count()
"""Tokens of the solvers in :data:`_PLACED_BY` (``id`` could be reused by a later object)."""


LINEAR_SOLVERS = ("mumps", "gamg", "elastic_amg", "lagged_lu")
"""The linear solvers of :class:`NonlinearSolver` (``solver.linear_solver`` adds ``auto``)."""

ELASTIC_AMG_OPTIONS = {
    "gamg": {
        "pc_type": "gamg",
        "pc_gamg_coarse_eq_limit": 1000,
        "mg_levels_ksp_type": "chebyshev",
        "mg_levels_pc_type": "jacobi",
    },
    "hypre": {
        "pc_type": "hypre",
        "pc_hypre_type": "boomeramg",
        "pc_hypre_boomeramg_nodal_coarsen": 6,
        "pc_hypre_boomeramg_vec_interp_variant": 3,
        "pc_hypre_boomeramg_strong_threshold": 0.5,
        "pc_hypre_boomeramg_coarsen_type": "HMIS",
        "pc_hypre_boomeramg_interp_type": "ext+i",
        "pc_hypre_boomeramg_P_max": 4,
    },
}
"""PETSc options (without the prefix) of the AMG of the elastic preconditioning matrix."""

ELASTIC_AMG_RTOL = {1: 1e-3, 2: 1e-3, 3: 1e-4}
"""``ksp_rtol`` of ``elastic_amg`` by the mesh's topological dimension (bench/README.md,
thirteenth and fourteenth series).  In 2D a looser solve costs a few more Newton iterations but
less time on every path measured: the biaxial hardening path at 1.01M dofs 11–16 % less, the
softening path at 187k 21 % less (108 × 0.666 s against 104 × 0.873 s, the same peak to 7
digits), the main demo's band at 47k 24 % less (197 against 260 s, band 62.22° against
62.25°).  In 3D it stays 1e-4: 1e-3 was faster on both 3D paths of the thirteenth series, but
the cylinder's band demo needed 31 % more Newton iterations at 1e-3 (its wall times, on a
drifting machine, did not compare), and 3e-3 took a softening path above 5 Newton iterations
per plastic step."""


BLOCK_STORAGE_SOLVERS = ("mumps", "lagged_lu", "elastic_amg")
"""Linear solvers whose Jacobian of a vector unknown is stored by nodal blocks (PETSc BAIJ).

dolfinx inserts each element matrix block by block (``MatSetValuesBlockedLocal``).  PETSc's
AIJ format expands every d × d block into scalar entries and searches each row for every one
of them; BAIJ stores and finds the block once.  For P2 tetrahedra (30 × 30 element matrices)
this made the insertion, not the cell kernel, the larger part of the Jacobian assembly: the
3D cylinder at 53,976 dofs assembled its Jacobian 2.4× faster as BAIJ (0.320 → 0.131 s per
Newton iteration, 1 rank), and FGMRES's products with it were faster too (bench/README.md).
MUMPS factors BAIJ as it does AIJ; GAMG (``gamg``, which builds its hierarchy from the
Jacobian itself) needs AIJ.  ``elastic_amg`` builds its AMG from the separate elastic matrix,
which stays AIJ."""


def jacobian_mat_type(linear_solver: str, V) -> str | None:
    """PETSc matrix type of the Jacobian of an unknown in space V with this linear solver.

    ``"baij"`` for a vector unknown (block size > 1) with a solver of
    :data:`BLOCK_STORAGE_SOLVERS`; None (PETSc's AIJ) otherwise, e.g. for the mixed
    velocity–pressure unknown of ``hopper_flow`` (block size 1).
    """
    if linear_solver in BLOCK_STORAGE_SOLVERS and V.dofmap.index_map_bs > 1:
        return "baij"
    return None


def uses_unassembled_jacobian(storage: str, linear_solver: str, comm) -> bool:
    """Whether the Jacobian is kept unassembled (PETSc MATIS) for ``solver.jacobian_storage``.

    Only ``elastic_amg`` can: FGMRES multiplies by the Jacobian and never factors it or builds
    an AMG from it.  ``auto`` keeps it unassembled on more than one rank, where PETSc's
    parallel block insertion (``MatSetValuesBlocked_MPIBAIJ``) made the assembly the part of a
    Newton iteration that scaled worst; a MATIS matrix takes each rank's cell contributions into
    its own sequential block matrix, with no messages (bench/README.md, ninth series).
    """
    if storage == "unassembled" and linear_solver != "elastic_amg":
        raise ConfigError(f"solver.jacobian_storage = 'unassembled' needs the linear solver "
                          f"elastic_amg, and this run uses {linear_solver!r}")
    return linear_solver == "elastic_amg" and (
        storage == "unassembled" or (storage == "auto" and comm.size > 1))


def unassembled_matrix(V, comm):
    """An empty PETSc MATIS matrix of a vector unknown in V, its local matrices sequential BAIJ.

    Rank by rank, the local matrix lives on the rank's dofs (owned and ghost, in dolfinx's local
    numbering, which is the MATIS local-to-global map), with the sparsity of the rank's cells;
    the global operator is the sum of the local ones.  dolfinx's ``MatSetValuesBlockedLocal``
    then inserts into it unchanged.
    """
    index_map, bs = V.dofmap.index_map, V.dofmap.index_map_bs
    n_local = index_map.size_local + index_map.num_ghosts
    global_blocks = np.asarray(index_map.local_to_global(np.arange(n_local, dtype=np.int32)),
                               dtype=PETSc.IntType)
    lgmap = PETSc.LGMap().create(global_blocks, bsize=bs, comm=comm)
    cells = compat.cell_dofs(V).astype(np.int64)
    k = cells.shape[1]
    pairs = np.unique((np.repeat(cells, k, axis=1) * n_local + np.tile(cells, (1, k))).ravel())
    rows, cols = pairs // n_local, (pairs % n_local).astype(PETSc.IntType)
    indptr = np.concatenate([[0], np.cumsum(np.bincount(rows, minlength=n_local))])
    n_owned, n_global = index_map.size_local * bs, index_map.size_global * bs
    A = PETSc.Mat().createIS(((n_owned, n_global), (n_owned, n_global)), lgmapr=lgmap,
                             lgmapc=lgmap, comm=comm)
    local = PETSc.Mat().createBAIJ((n_local * bs, n_local * bs), bs,
                                   csr=(indptr.astype(PETSc.IntType), cols), comm=PETSc.COMM_SELF)
    A.setISLocalMat(local)
    A.setUp()
    return A


def owned_dirichlet_dofs(V, bcs):
    """The unrolled local dofs of the Dirichlet conditions that this rank owns (sorted, unique).

    dolfinx puts the unit diagonal of a Dirichlet row on every rank that has the dof, ghosts
    included (an assembled matrix inserts it, so it counts once); in an unassembled matrix the
    copies would add up, so only the owner puts it there.
    """
    n_owned = V.dofmap.index_map.size_local * V.dofmap.index_map_bs
    dofs = [np.asarray(bc.dof_indices()[0]) for bc in bcs]
    dofs = np.unique(np.concatenate(dofs)) if dofs else np.zeros(0, dtype=np.int32)
    return dofs[dofs < n_owned].astype(PETSc.IntType)


def assemble_unassembled(A, form, bcs, dirichlet_rows):
    """Add the cell matrices of a compiled bilinear form into the MATIS matrix A (zeroed by the
    caller), the unit diagonal of the Dirichlet rows only on ``dirichlet_rows``, an (n, 1)
    array of :func:`owned_dirichlet_dofs`; A still needs its final assembly."""
    fem.petsc.assemble_matrix(A, form, bcs=bcs, diagonal=0.0)
    A.setValuesLocalRCV(dirichlet_rows, dirichlet_rows,
                        np.ones(dirichlet_rows.shape, dtype=PETSc.ScalarType),
                        addv=PETSc.InsertMode.INSERT_VALUES)


LAGGED_LU_REFACTOR_ITS = 8
"""``lagged_lu`` refactors the Jacobian when a Krylov solve on the old LU took more iterations
than this (a triangular solve costs a few per cent of a factorization in 3D)."""


def rigid_body_modes(V):
    """Near-nullspace of 2D/3D elasticity (translations and rotations) for GAMG."""
    mesh = V.mesh
    gdim = mesh.geometry.dim
    x = V.tabulate_dof_coordinates()
    n_local = V.dofmap.index_map.size_local
    bs = V.dofmap.index_map_bs
    modes = 3 if gdim == 2 else 6
    basis = [compat.create_vec(V) for _ in range(modes)]
    arrays = [np.zeros((n_local, bs)) for _ in range(modes)]
    xl = x[:n_local]
    for i in range(gdim):
        arrays[i][:, i] = 1.0
    if gdim == 2:
        arrays[2][:, 0], arrays[2][:, 1] = -xl[:, 1], xl[:, 0]
    else:
        arrays[3][:, 0], arrays[3][:, 1] = -xl[:, 1], xl[:, 0]
        arrays[4][:, 1], arrays[4][:, 2] = -xl[:, 2], xl[:, 1]
        arrays[5][:, 0], arrays[5][:, 2] = xl[:, 2], -xl[:, 0]
    for vec, arr in zip(basis, arrays):
        with vec.localForm() as loc:
            loc.set(0.0)
        vec.setArray(arr.ravel())
    ortho = PETSc.NullSpace().create(vectors=_orthonormal(basis), comm=mesh.comm)
    return ortho


def _orthonormal(vecs):
    out = []
    for v in vecs:
        w = v.copy()
        for u in out:
            w.axpy(-w.dot(u), u)
        w.normalize()
        out.append(w)
    return out


class NonlinearSolver:
    """SNES for ``F(u; v) = 0`` with Jacobian form ``J``; Dirichlet ``bcs`` in Newton form.

    ``linear_solver`` (see :data:`LINEAR_SOLVERS`):

    * ``"mumps"``: LU of the Jacobian (MUMPS), refactored every Newton iteration;
    * ``"gamg"``: GMRES + GAMG of the Jacobian with the rigid-body near-nullspace, the AMG
      rebuilt every Newton iteration (``ksp_type`` may be set to ``cg`` for symmetric tangents);
    * ``"elastic_amg"``: FGMRES on the Jacobian preconditioned by an AMG (``amg``: ``"gamg"``
      with the rigid-body near-nullspace, or ``"hypre"`` BoomerAMG with nodal coarsening) of a
      fixed preconditioning matrix ``P_form`` — the elastic stiffness
      (:func:`fenicsgran.forms.elastic_stiffness`).  P is assembled once, with the Dirichlet
      rows of the Jacobian, and its AMG is set up at the first solve and kept for every Newton
      iteration and step of the run (PETSc skips ``PCSetUp`` while P is unchanged): a Newton
      iteration costs one Jacobian assembly and the Krylov iterations, no factorization and no
      AMG set-up.  Krylov tolerance :data:`ELASTIC_AMG_RTOL` by the mesh's dimension
      (right-preconditioned FGMRES, so on the true residual).
    * ``"lagged_lu"``: GMRES on the Jacobian preconditioned by the MUMPS LU of an earlier
      Jacobian, refactored only when the last Krylov solve needed more than
      ``LAGGED_LU_REFACTOR_ITS`` iterations or failed (the preconditioning matrix is a second
      copy of the Jacobian, taken at refactoring; PETSc skips ``PCSetUp`` while it is
      unchanged, across Newton iterations and steps).  ``ksp_rtol = 1e-8`` with right
      preconditioning, at most 30 iterations (a failed Krylov solve gives Newton its best
      iterate and forces the refactorization): Newton sees an (almost) exact solve, so its
      iterations are those of ``mumps``; a Newton iteration costs a Jacobian assembly and a few
      triangular solves instead of a factorization.

    ``extra_defaults``: further PETSc options (without the prefix) a driver needs
    by default (a user's options still take precedence); ``prefix``: the options prefix
    (``fenicsgran_``; a second solver of a driver takes its own).
    """

    def __init__(
        self, F_form, J_form, u: fem.Function, bcs, cfg, comm, linear_solver: str = "mumps",
        extra_defaults: dict | None = None,
        prefix: str = PREFIX,
        P_form=None,
        amg: str = "gamg",
    ):
        if linear_solver not in LINEAR_SOLVERS:
            raise ValueError(f"linear_solver {linear_solver!r} is not one of {LINEAR_SOLVERS}")
        if linear_solver == "elastic_amg" and P_form is None:
            raise ValueError("linear_solver 'elastic_amg' needs the preconditioning form P_form")
        self.u = u
        self.bcs = bcs
        self.F = fem.form(F_form)
        self.J = fem.form(J_form)
        self.b = fem.petsc.create_vector(self.F)
        self.mat_type = jacobian_mat_type(linear_solver, u.function_space)
        """PETSc type of the Jacobian (None: AIJ), see :data:`BLOCK_STORAGE_SOLVERS`."""
        self.unassembled = uses_unassembled_jacobian(cfg.jacobian_storage, linear_solver, comm)
        """True when the Jacobian is a PETSc MATIS (:func:`uses_unassembled_jacobian`)."""
        if self.unassembled:
            self.A = unassembled_matrix(u.function_space, comm)
            self._dirichlet_rows = owned_dirichlet_dofs(u.function_space, bcs)[:, None]
            log.info("Jacobian kept unassembled (PETSc MATIS, %d rank(s)): "
                     "solver.jacobian_storage = %r", comm.size, cfg.jacobian_storage)
        else:
            self.A = compat.create_matrix(self.J, self.mat_type)
        self.P = None  # the fixed preconditioning matrix of "elastic_amg"
        self.x = compat.petsc_vec(u).copy()  # SNES iterate: a copy, never the Function's own Vec
        self.snes = PETSc.SNES().create(comm)
        self.snes.setOptionsPrefix(prefix)
        opts = PETSc.Options()
        defaults = {
            "snes_type": "newtonls",
            "snes_linesearch_type": cfg.linesearch,
            "snes_linesearch_max_it": cfg.linesearch_max_it,
            "snes_rtol": cfg.snes_rtol,
            "snes_atol": cfg.snes_atol,
            "snes_stol": cfg.snes_stol,
            "snes_max_it": cfg.snes_max_it,
            "snes_divergence_tolerance": 1e8,
        }
        if linear_solver == "mumps":
            defaults.update(
                {"ksp_type": "preonly", "pc_type": "lu", "pc_factor_mat_solver_type": "mumps"}
            )
        elif linear_solver == "lagged_lu":
            defaults.update(
                {
                    "ksp_type": "gmres",
                    "ksp_pc_side": "right",
                    "ksp_rtol": 1e-8,
                    "ksp_atol": 1e-14,
                    "ksp_max_it": 30,
                    "ksp_gmres_restart": 30,
                    "pc_type": "lu",
                    "pc_factor_mat_solver_type": "mumps",
                    # a Krylov solve that fails on an old LU does not end the Newton solve: its
                    # best iterate is the step, and the next iteration refactors
                    "snes_max_linear_solve_fail": 1000,
                }
            )
            self.P = compat.create_matrix(self.J, self.mat_type)   # a copy of A's kind
            self.refactorizations = 0
        elif linear_solver == "elastic_amg":
            if amg not in ELASTIC_AMG_OPTIONS:
                raise ValueError(f"amg {amg!r} is not one of {tuple(ELASTIC_AMG_OPTIONS)}")
            defaults.update(
                {
                    "ksp_type": "fgmres",
                    "ksp_rtol": ELASTIC_AMG_RTOL[u.function_space.mesh.topology.dim],
                    "ksp_atol": 1e-14,
                    "ksp_max_it": 400,
                    "ksp_gmres_restart": 100,
                    **ELASTIC_AMG_OPTIONS[amg],
                }
            )
            with timers.region("fenicsgran: preconditioner assembly"):
                self.P = fem.petsc.assemble_matrix(fem.form(P_form), bcs=bcs)
                self.P.assemble()
            self.P.setNearNullSpace(rigid_body_modes(u.function_space))
        else:
            defaults.update(
                {
                    "ksp_type": "gmres",
                    "ksp_rtol": 1e-10,
                    "ksp_atol": 1e-14,
                    "ksp_max_it": 500,
                    "pc_type": "gamg",
                    "pc_gamg_coarse_eq_limit": 1000,
                    "mg_levels_ksp_type": "chebyshev",
                    "mg_levels_pc_type": "jacobi",
                    "ksp_gmres_restart": 100,
                }
            )
            self.A.setNearNullSpace(rigid_body_modes(u.function_space))
        defaults.update(extra_defaults or {})
        ours = {}  # options this solver puts in the global database, removed once read
        for key, value in defaults.items():
            # (asking an earlier solver's option with hasName would mark it as read)
            if prefix + key in _PLACED_BY or not opts.hasName(prefix + key):
                ours[prefix + key] = value
        for key, value in cfg.petsc_options.items():
            ours[prefix + key.lstrip("-")] = value
        self._owner = (next(_SOLVER_TOKENS), prefix)   # this solver's entry in _PLACED_BY
        self._ours = ours
        self._place_options()
        self.snes.setFunction(self._residual, self.b)
        # the preconditioner is built from P (A itself when there is none); P never changes, so
        # its PC is set up once and kept (PCSetUp sees the same matrix state)
        self.snes.setJacobian(self._jacobian, self.A, self.P)
        self.snes.setMonitor(self._monitor)
        self.snes.setFromOptions()
        self.snes.getKSP().setFromOptions()
        self.max_function_evaluations = self.snes.getMaxFunctionEvaluations()
        """PETSc's limit of residual evaluations per solve (``snes_max_funcs``); the monitor
        lowers it to stop a signalled solve, :meth:`solve` restores it."""
        self._user = [prefix + key.lstrip("-") for key in cfg.petsc_options]
        # the user's options that the set-up has not read: only these can be typos (one read
        # here and re-placed before the first solve would be unread again, and is not)
        unread = set(environment.unused_petsc_options()) if self._user else set()
        self._unread_at_setup = {name for name in self._user if f"-{name}" in unread}
        self.unused_options: list = []
        """``solver.petsc_options`` that PETSc never read (typos), found after the first solve."""
        self.comm = comm
        self.interrupted = 0
        """The signal that stopped the last solve (0: none), see :mod:`fenicsgran.interrupt`."""
        self.snes.setConvergenceHistory(reset=True)
        self.linear_solver = linear_solver
        self.reference_norm = 0.0
        self.atol_floor = self.snes.getTolerances()[1]
        self.max_it = self.snes.getTolerances()[3]
        self.atol_relative = cfg.snes_atol_relative
        self.before_assembly = []
        """Callables run whenever ``u`` takes a new iterate, before any assembly (e.g. the
        re-linearization of a quadrature-point function of u)."""

    def _monitor(self, snes, its, fnorm):
        """After every Newton iteration (collective): stop the solve if a rank was signalled.

        The solve is stopped through its limit of residual evaluations, which PETSc's default
        convergence test checks right after the monitors: set to the count reached, it ends the
        solve at this iteration (diverged, function count).  A converged reason set here would be
        reset by that test, and the iteration limit is read once per solve, so the solve would
        go on to ``snes_max_it``.  :meth:`solve` restores the limit for the next solve."""
        if its == 0:
            return
        signum = interrupt.requested(self.comm)
        if signum:
            self.interrupted = signum
            snes.setMaxFunctionEvaluations(snes.getFunctionEvaluations())

    def _update(self, x):
        x.ghostUpdate(addv=PETSc.InsertMode.INSERT, mode=PETSc.ScatterMode.FORWARD)
        x.copy(compat.petsc_vec(self.u))
        self.u.x.scatter_forward()
        for hook in self.before_assembly:
            hook()

    def _residual(self, snes, x, b):
        with timers.region("fenicsgran: residual assembly"):
            self._update(x)
            with b.localForm() as b_local:
                b_local.set(0.0)
            fem.petsc.assemble_vector(b, self.F)
            compat.apply_lifting(b, [self.J], [self.bcs], x0=[x], alpha=-1.0)
            b.ghostUpdate(addv=PETSc.InsertMode.ADD, mode=PETSc.ScatterMode.REVERSE)
            compat.set_bc(b, self.bcs, x, -1.0)

    def _jacobian(self, snes, x, A, P):
        """Assemble the Jacobian into A (never into a separate, fixed preconditioning matrix P;
        ``lagged_lu`` copies it into P when it refactors)."""
        with timers.region("fenicsgran: Jacobian assembly"):
            self._update(x)
            A.zeroEntries()
            # the cell kernels and the insertion (and the flush)
            with timers.region("fenicsgran: Jacobian cell kernels"):
                if self.unassembled:   # the unit diagonal of the Dirichlet rows: by the owner
                    assemble_unassembled(A, self.J, self.bcs, self._dirichlet_rows)
                else:
                    fem.petsc.assemble_matrix(A, self.J, bcs=self.bcs)
            A.assemble()
        if self.linear_solver == "lagged_lu" and self._refactor_due():
            if self.refactorizations == 0:   # P takes J's sparsity from its first assembly
                fem.petsc.assemble_matrix(self.P, self.J, bcs=self.bcs)
                self.P.assemble()
            else:
                A.copy(self.P, structure=PETSc.Mat.Structure.SAME_NONZERO_PATTERN)
            self.refactorizations += 1

    def _refactor_due(self) -> bool:
        """``lagged_lu``: refactor before this linear solve?  At the first one, and when the
        last Krylov solve took more than ``LAGGED_LU_REFACTOR_ITS`` iterations or failed."""
        if self.refactorizations == 0:
            return True
        ksp = self.snes.getKSP()
        return ksp.getConvergedReason() <= 0 or ksp.getIterationNumber() > LAGGED_LU_REFACTOR_ITS

    def _place_options(self) -> None:
        """Put this solver's options (``self._ours``) into PETSc's global database, as its own.
        Done at construction (``setFromOptions``) and again before the first solve, where the
        preconditioner's set-up reads the rest (GAMG's ``mg_levels_*``): another solver of the
        same prefix made in between may have replaced them with its own."""
        opts = PETSc.Options()
        prefix = self._owner[1]
        for name, placed in list(_PLACED_BY.items()):   # another solver's, of this prefix
            if placed[1] == prefix and placed != self._owner and name not in self._ours:
                opts.delValue(name)
                del _PLACED_BY[name]
        for name, value in self._ours.items():
            # only if displaced: re-setting an option, or asking for it (hasName), would
            # change its "used" mark, by which a typo is found after the solve
            if _PLACED_BY.get(name) != self._owner:
                opts[name] = value
                _PLACED_BY[name] = self._owner

    def discard_unread_options(self) -> None:
        """Remove this solver's options (defaults and ``solver.petsc_options``) from PETSc's
        database: after its first solve, or if it never solves (a fallback solver that was not
        needed, such as the flow driver's Picard retry), so that they are neither reported as
        unused (typos) nor taken by a later solver as the user's.  An option that a later
        solver of the same prefix has placed since is that solver's, and stays."""
        opts = PETSc.Options()
        for name in self._ours:
            if _PLACED_BY.get(name) == self._owner:
                opts.delValue(name)
                del _PLACED_BY[name]
        self._ours = {}

    def __del__(self):
        # a solver collected before its first solve takes its options with it (a later solver
        # of its prefix would remove them anyway, at its construction)
        if getattr(self, "_ours", None) and not PETSc.Sys.isFinalized():
            self.discard_unread_options()

    @property
    def last_residual(self) -> float:
        """The residual norm at the end of the last solve (NaN before any)."""
        history = self.snes.getConvergenceHistory()[0]
        its = self.snes.getIterationNumber()
        return float(history[its]) if len(history) > its else float("nan")

    def solve(self, max_it: int | None = None) -> "SolveResult":
        """One nonlinear solve from the current ``u``; ``u`` holds the result (or last iterate)."""
        compat.petsc_vec(self.u).copy(self.x)
        # absolute tolerance relative to the largest initial residual seen so far (a force
        # scale of the run), so that a step whose predictor is already exact converges at once
        self._residual(self.snes, self.x, self.b)
        self.reference_norm = max(self.reference_norm, self.b.norm())
        self.snes.setTolerances(atol=max(self.atol_floor, self.atol_relative * self.reference_norm),
                                max_it=max_it if max_it is not None else self.max_it)
        self.interrupted = 0
        self.snes.setMaxFunctionEvaluations(self.max_function_evaluations)
        if self._ours:
            self._place_options()
        self.snes.solve(None, self.x)
        if self._ours:
            left = set(environment.unused_petsc_options())
            self.unused_options = [f"-{name}" for name in self._user
                                   if f"-{name}" in left and name in self._unread_at_setup]
            self.discard_unread_options()
        reason = self.snes.getConvergedReason()
        residuals = [float(r) for r in self.snes.getConvergenceHistory()[0]]
        its = self.snes.getIterationNumber()
        self._update(self.x)
        return SolveResult(
            converged=reason > 0,
            reason=int(reason),
            iterations=int(its),
            residuals=residuals[: its + 1],
        )


@dataclass
class SolveResult:
    """A SNES solve: converged, its reason, the iterations and the residual norms."""

    converged: bool
    reason: int
    iterations: int
    residuals: list


class StepController:
    """Adaptive pseudo-time steps: cut on divergence, grow after easy steps.

    All sizes in s.  ``dt_max`` also carries any stability bound of the
    material (Perzyna: η/Δt above the softening modulus).
    """

    def __init__(
        self, dt0: float, dt_min: float, dt_max: float, grow: float, cut: float, easy_its: int
    ):
        if dt_min > dt_max:
            dt_min = dt_max
        self.dt = min(dt0, dt_max)
        self.failed_dt = None   # the step that failed last, until one is accepted (s)
        self.dt_min, self.dt_max, self.grow, self.cut, self.easy = (
            dt_min,
            dt_max,
            grow,
            cut,
            easy_its,
        )

    def reset(self, dt0: float, dt_min: float, dt_max: float) -> None:
        """A new nominal step (a new stage of the run), s."""
        self.dt_min, self.dt_max = min(dt_min, dt_max), dt_max
        self.dt = min(dt0, dt_max)
        self.failed_dt = None

    def accepted(self, iterations: int) -> None:
        """A step converged in ``iterations``: grow the next step if that was easy."""
        self.failed_dt = None
        if iterations <= self.easy:
            self.dt = min(self.dt * self.grow, self.dt_max)

    def rejected(self, dt_tried: float | None = None) -> bool:
        """Cut the step that failed, ``dt_tried`` (s; default the controller's own): a step
        shortened to land on a breakpoint or the end is smaller than the controller's, and
        cutting only the latter could give the same failed step again.  False when the step
        would fall below the minimum (the run must stop)."""
        if dt_tried is not None:
            self.dt = min(self.dt, dt_tried)
        self.failed_dt = self.dt
        self.dt *= self.cut
        return self.dt >= self.dt_min * (1 - 1e-12)

    def next_dt(self, t: float, t_end: float) -> float:
        """The next step from t, landing on t_end without leaving a sliver and never above
        ``dt_max`` (s): a remainder up to 1.25 steps is taken in one step if that is within
        ``dt_max`` and shorter than a step that has just failed, else in two equal ones.  (With
        ``cut`` > 0.8 the cut step of a failed last step would otherwise be stretched back to
        the very step that failed.)"""
        remaining = t_end - t
        dt = min(self.dt, remaining)
        if remaining - dt < 0.25 * dt:  # avoid a sliver of a last step
            limit = self.dt_max * (1 + 1e-12)
            if self.failed_dt is not None:
                limit = min(limit, self.failed_dt * (1 - 1e-12))
            dt = remaining if remaining <= limit else 0.5 * remaining
        dt = dt if not math.isclose(dt, 0.0) else remaining
        if t + dt == t:   # the time would not move: a run of endless steps
            raise RuntimeError(f"the step dt = {dt:g} s does not advance the time t = {t:g} s "
                               f"(below its floating-point resolution): a step option (e.g. "
                               f"loading.discharge_dt) or the material's stable step is too "
                               f"small")
        return dt
