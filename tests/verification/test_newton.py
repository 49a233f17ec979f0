"""Nonlinear core: quadratic Newton convergence, linear solvers, clean stop on failure."""
import csv
import re
import json

import numpy as np
import pytest
from mpi4py import MPI

from fenicsgran.config import load_config
from fenicsgran.schema import ConfigError
from fenicsgran.registry import build_problem
from fenicsgran.simulation import Simulation

SMALL = ["mesh.size=0.08", "loading.axial_strain=0.012", "loading.steps=24",
         "material.variant=constant_angles", "material.phi_deg=35", "material.psi_deg=5",
         "material.H=40e3", "material.softening=1e6"]


def simulate(overrides):
    cfg = load_config("biaxial", overrides=overrides)
    problem = build_problem(cfg, MPI.COMM_WORLD)
    sim = Simulation(cfg, problem, MPI.COMM_WORLD)
    stats = sim.run()
    return sim, problem, stats


@pytest.fixture(scope="module")
def lu_run():
    """The SMALL biaxial run with MUMPS (sim, problem, stats): the reference of this module."""
    return simulate(SMALL + ["solver.linear_solver=mumps"])


def convergence_orders(r):
    """Estimated orders log(r_{k+1}/r_k)/log(r_k/r_{k-1}) while above the roundoff floor."""
    r = np.asarray(r)
    return [np.log(r[k + 1] / r[k]) / np.log(r[k] / r[k - 1]) for k in range(1, len(r) - 1)]


def test_newton_converges_quadratically_in_plastic_steps(lu_run):
    sim, problem, stats = lu_run
    assert stats.converged
    plastic = [r for r, row in zip(sim.residual_log, range(len(sim.residual_log))) if len(r) >= 4]
    assert plastic, "no step needed 3 or more Newton iterations: nothing plastic was tested"
    best = []
    for r in plastic:
        floor = 1e3 * np.finfo(float).eps * max(r)
        above = [x for x in r if x > floor]
        if len(above) >= 4:
            best.append(max(convergence_orders(above)[-2:]))
    assert best, "no plastic step with enough iterations above roundoff"
    # the tangent is the exact derivative of the discrete update: order 2 asymptotically
    assert np.median(best) > 1.7, best


def test_gamg_and_mumps_give_the_same_answer(lu_run):
    """Also the two storages of the tangent: MUMPS factors it stored by nodal blocks (BAIJ),
    GAMG takes it as AIJ; the same peak to 1e-6."""
    sim_lu, p_lu, s_lu = lu_run
    sim_mg, p_mg, s_mg = simulate(SMALL + ["solver.linear_solver=gamg"])
    assert s_lu.converged and s_mg.converged
    assert sim_lu.solver.A.getType().endswith("baij") and sim_lu.solver.A.getBlockSize() == 2
    assert sim_mg.solver.A.getType().endswith("aij")
    assert not sim_mg.solver.A.getType().endswith("baij")
    assert p_mg.peak[1] == pytest.approx(p_lu.peak[1], rel=1e-6)


def test_jacobian_storage_follows_the_solver_and_the_unknown():
    """BAIJ for a vector unknown with MUMPS, lagged LU and the elastic AMG; AIJ for GAMG (which
    builds its hierarchy from the tangent itself) and for a scalar unknown."""
    from dolfinx import mesh

    from fenicsgran import compat
    from fenicsgran.solver import jacobian_mat_type

    square = mesh.create_unit_square(MPI.COMM_WORLD, 2, 2)
    V = compat.vector_space(square, 2)
    S = compat.scalar_space(square, "Lagrange", 2)
    for solver in ("mumps", "lagged_lu", "elastic_amg"):
        assert jacobian_mat_type(solver, V) == "baij"
        assert jacobian_mat_type(solver, S) is None
    assert jacobian_mat_type("gamg", V) is None


def test_elastic_amg_matches_mumps_with_one_preconditioner_setup(lu_run):
    """FGMRES + the AMG of the elastic stiffness (set up once, kept for the whole run), solved
    to the 3D default ``ksp_rtol`` 1e-4: the same peak as LU, the Newton iterations of LU
    (within 10 %), and a single AMG set-up."""
    from petsc4py import PETSc

    PETSc.Log.begin()
    _, p_lu, s_lu = lu_run
    setups = PETSc.Log.Event("PCSetUp").getPerfInfo()["count"]
    sim, p_el, s_el = simulate(SMALL + ["solver.linear_solver=elastic_amg",
                                        "solver.petsc_options.ksp_rtol=1e-4"])
    assert sim.linear_solver == "elastic_amg" and s_lu.converged and s_el.converged
    # one AMG set-up for the whole run: PETSc logs it as 2 PCSetUp events (the GAMG PC and its
    # nested level PC); rebuilt per Newton iteration it would be ≥ 2 × the iterations
    setups = PETSc.Log.Event("PCSetUp").getPerfInfo()["count"] - setups
    assert 1 <= setups <= 2 and s_el.newton_iterations >= 10, (setups, s_el.newton_iterations)
    ksp = sim.solver.snes.getKSP()
    assert ksp.getType() == "fgmres" and ksp.getPC().getType() == "gamg"
    A, P = ksp.getOperators()
    assert P.handle == sim.solver.P.handle and A.handle == sim.solver.A.handle
    assert sim.solver.snes.getLinearSolveIterations() > 0
    assert p_el.peak[1] == pytest.approx(p_lu.peak[1], rel=1e-6)
    assert s_el.newton_iterations <= 1.1 * s_lu.newton_iterations


def test_elastic_amg_in_2d_solves_looser_and_reaches_the_peak_of_lu(lu_run):
    """The 2D default of ``elastic_amg`` is ``ksp_rtol`` 1e-3 (``ELASTIC_AMG_RTOL``: a few
    more Newton iterations, less time on large 2D paths, bench/README.md): the Newton steps are
    inexact, but every step still converges to the SNES tolerance, so the peak is LU's (1e-6),
    and the path stays within 5 Newton iterations a step on average (its steps, elastic ones
    included: 2.2 measured)."""
    from fenicsgran.solver import ELASTIC_AMG_RTOL

    _, p_lu, s_lu = lu_run
    sim, p_el, s_el = simulate(SMALL + ["solver.linear_solver=elastic_amg"])
    assert s_el.converged
    assert sim.solver.snes.getKSP().getTolerances()[0] == pytest.approx(ELASTIC_AMG_RTOL[2])
    assert p_el.peak[1] == pytest.approx(p_lu.peak[1], rel=1e-6)
    assert s_el.newton_iterations <= 5 * s_el.steps


def test_lagged_lu_matches_mumps_with_fewer_factorizations(lu_run):
    """GMRES on the Jacobian with the LU of an earlier Jacobian: the peak of LU (1e-6), the
    Newton iterations of LU (within 10 %), and fewer factorizations than Newton iterations —
    counted by PETSc (PCSetUp events) and by the solver's own refactorization count."""
    from petsc4py import PETSc

    PETSc.Log.begin()
    _, p_lu, s_lu = lu_run
    setups = PETSc.Log.Event("PCSetUp").getPerfInfo()["count"]
    sim, p_lag, s_lag = simulate(SMALL + ["solver.linear_solver=lagged_lu"])
    setups = PETSc.Log.Event("PCSetUp").getPerfInfo()["count"] - setups
    assert sim.linear_solver == "lagged_lu" and s_lag.converged
    refactorizations = sim.solver.refactorizations
    assert 1 <= setups <= refactorizations + 1, (setups, refactorizations)
    assert refactorizations < 0.5 * s_lag.newton_iterations, (
        refactorizations, s_lag.newton_iterations)
    ksp = sim.solver.snes.getKSP()
    assert ksp.getType() == "gmres" and ksp.getPC().getType() == "lu"
    assert p_lag.peak[1] == pytest.approx(p_lu.peak[1], rel=1e-6)
    assert s_lag.newton_iterations <= 1.1 * s_lu.newton_iterations


def test_elastic_preconditioner_is_the_elastic_stiffness():
    """P of elastic_amg is the isotropic elastic stiffness of the material's moduli: its
    energy of the homogeneous strain u = ε x (away from the Dirichlet rows) is ε : C : ε V."""
    import ufl
    from dolfinx import fem

    from fenicsgran import forms

    cfg = load_config("biaxial", overrides=["mesh.size=0.2", "solver.linear_solver=mumps"])
    problem = build_problem(cfg, MPI.COMM_WORLD)
    sim = Simulation(cfg, problem, MPI.COMM_WORLD)
    K, G = forms.isotropic_moduli(sim.material.wave_modulus, sim.material.poisson_ratio)
    assert K == pytest.approx(sim.material.K, rel=1e-12)
    assert G == pytest.approx(sim.material.G, rel=1e-12)
    w = fem.Function(sim.V)
    w.interpolate(lambda x: np.vstack([0.002 * x[0], -0.001 * x[1]]))
    energy = MPI.COMM_WORLD.allreduce(fem.assemble_scalar(fem.form(ufl.replace(
        forms.elastic_stiffness(sim, ufl.TrialFunction(sim.V), ufl.TestFunction(sim.V)),
        {ufl.TrialFunction(sim.V): w, ufl.TestFunction(sim.V): w}))), op=MPI.SUM)
    eps = np.diag([0.002, -0.001, 0.0])
    sigma = 2 * G * (eps - np.trace(eps) / 3 * np.eye(3)) + K * np.trace(eps) * np.eye(3)
    volume = MPI.COMM_WORLD.allreduce(fem.assemble_scalar(fem.form(1.0 * sim.dx)), op=MPI.SUM)
    assert energy == pytest.approx(float(np.sum(sigma * eps)) * volume, rel=1e-10)


def test_auto_picks_lu_for_small_and_elastic_amg_for_large_problems():
    from fenicsgran.config import SolverConfig
    from fenicsgran.simulation import auto_linear_solver

    cfg = SolverConfig()
    assert auto_linear_solver(cfg, cfg.auto_direct_max_dofs, 2) == "mumps"
    assert auto_linear_solver(cfg, cfg.auto_direct_max_dofs + 1, 2) == "elastic_amg"
    assert auto_linear_solver(cfg, cfg.auto_direct_max_dofs_3d, 3) == "mumps"
    assert auto_linear_solver(cfg, cfg.auto_direct_max_dofs_3d + 1, 3) == "elastic_amg"
    cfg.linear_solver = "gamg"
    assert auto_linear_solver(cfg, 10, 2) == "gamg"


def test_auto_gives_the_hencky_cone_a_direct_solve_not_the_elastic_amg(run_cli, tmp_path):
    """On the cone the Hencky-cone tangent is the Stokes η/Δt, orders below the elastic μ:
    in a 3D cylinder of stiff grains (k = μ = 1e9 Pa, η = 1e3 Pa·s) FGMRES with the AMG of the
    elastic stiffness failed a linear solve from the second step on (181 cuts in 291 steps), so
    ``auto`` gives this model MUMPS at every size; the Nikolaevskii model keeps elastic_amg
    above the direct limit.  With MUMPS that run cuts no step; the limit, which auto no longer
    reads for this model, is refused."""
    from fenicsgran.config import SolverConfig
    from fenicsgran.materials.hencky_cone import HenckyCone, HenckyConeConfig
    from fenicsgran.materials.nikolaevskii import NikolaevskiiConfig, NikolaevskiiPerzyna
    from fenicsgran.simulation import auto_linear_solver

    cfg = SolverConfig()
    cone, nik = HenckyCone(HenckyConeConfig()), NikolaevskiiPerzyna(NikolaevskiiConfig())
    big = cfg.auto_direct_max_dofs_3d + 1
    assert auto_linear_solver(cfg, big, 3, cone) == "mumps"
    assert auto_linear_solver(cfg, big, 3, nik) == "elastic_amg"
    stiff = ["mesh.formulation=3d", "mesh.size=0.25", "material.k=1e9", "material.mu=1e9",
             "material.eta=1e3", "loading.steps=10", "loading.axial_strain=0.005",
             "output.xdmf_every=0", "output.plots=false"]
    with pytest.raises(ConfigError, match="solver.auto_direct_max_dofs_3d is not used"):
        load_config("cylinder", model="hencky_cone",
                    overrides=[*stiff, "solver.auto_direct_max_dofs_3d=1000"])
    load_config("cylinder", model="nikolaevskii",   # read there: accepted
                overrides=["mesh.formulation=3d", "solver.auto_direct_max_dofs_3d=1000"])
    proc = run_cli(["run", "cylinder", "--model", "hencky_cone", "-o", str(tmp_path), "--quiet",
                    *sum((["--set", o] for o in stiff), [])])
    assert proc.returncode == 0, proc.stderr
    s = json.loads((tmp_path / "summary.json").read_text())
    assert s["linear_solver"] == "mumps", s["linear_solver"]
    assert s["steps"] == 10, s["steps"]   # no step cut (elastic_amg: a cut from step 2 on)


def test_elastic_amg_asked_for_the_hencky_cone_is_used_with_a_warning(caplog):
    """An explicit elastic_amg is the user's choice: it is kept for the Hencky cone, but the run
    says (once, on rank 0) that its linear solves may fail; the Nikolaevskii model is silent."""
    for model, warned in (("hencky_cone", True), ("nikolaevskii", False)):
        cfg = load_config("cylinder", model=model,
                          overrides=["mesh.size=0.25", "solver.linear_solver=elastic_amg"])
        caplog.clear()
        with caplog.at_level("WARNING", logger="fenicsgran"):
            sim = Simulation(cfg, build_problem(cfg, MPI.COMM_WORLD), MPI.COMM_WORLD)
        assert sim.linear_solver == "elastic_amg"
        said = [r.getMessage() for r in caplog.records if "preconditions" in r.getMessage()]
        assert len(said) == (1 if warned else 0), (model, said)


def test_run_that_cannot_continue_stops_cleanly(run_cli, tmp_path):
    """Newton limited to 1 iteration fails once plastic flow starts: the step is cut to the
    minimum, the run stops with converged=false, exit code 1, and keeps what it wrote."""
    proc = run_cli(["run", "biaxial", "-o", str(tmp_path), "--quiet",
                    "--set", "solver.snes_max_it=1", "--set", "solver.min_dt_fraction=0.1",
                    "--set", "mesh.size=0.1", "--set", "output.xdmf_every=1"])
    assert proc.returncode == 1, proc.stdout + proc.stderr
    summary = json.loads((tmp_path / "summary.json").read_text())
    assert summary["converged"] is False
    assert summary["steps"] > 0
    with open(tmp_path / "history.csv") as fh:
        rows = list(csv.DictReader(fh))
    assert len(rows) == summary["steps"]
    assert float(rows[-1]["axial_strain"]) < 0.03   # stopped before the end
    xdmf = (tmp_path / "biaxial.xdmf").read_text()
    assert xdmf.strip().endswith("</Xdmf>")


def test_snes_test_jacobian_is_usable(run_cli, tmp_path):
    """PETSc's Jacobian check runs on the model; its reported ratio is small in a plastic step."""
    proc = run_cli(["run", "biaxial", "-o", str(tmp_path),
                    "--set", "mesh.size=0.25", "--set", "loading.steps=6", "--set",
                    "loading.axial_strain=0.012",
                    "--set", "material.variant=constant_angles", "--set", "material.phi_deg=30",
                    "-fenicsgran_snes_test_jacobian"])
    assert proc.returncode == 0, proc.stdout + proc.stderr
    ratios = [float(m) for m in re.findall(r"\|\|J - Jfd\|\|_F/\|\|J\|\|_F = ([0-9.eE+-]+),",
                                           proc.stdout)]
    assert len(ratios) > 6, proc.stdout[-2000:]
    # elastic first step ~1e-11; plastic steps ~1e-5 (finite differences across the
    # elastic/plastic kink); a wrong tangent gives O(0.1)
    assert max(ratios) < 1e-4, ratios
