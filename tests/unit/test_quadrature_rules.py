"""Quadrature-point state refuses a rule with a weight <= 0 or too few points (config errors).

basix 0.5's 'default' tetrahedron rule of degree 3 is Keast's 5-point rule, whose centre weight
is -2/15 of the cell: plastic state there would dissipate with the wrong sign.  Which degrees
are refused is read from basix itself, so the test holds on other basix versions too.  A rule
below the degree of the elastic stiffness's integrand leaves zero-energy modes; the test counts
them in the assembled stiffness (its eigenvalues), independently of the rule the guard applies.
"""
import json

import basix
import dolfinx.mesh
import numpy as np
import pytest
from mpi4py import MPI

import ufl
from dolfinx import fem
import dolfinx.fem.petsc  # noqa: F401

from fenicsgran import compat
from fenicsgran.config import min_stiffness_degree
from fenicsgran.quadrature import QuadratureData
from fenicsgran.schema import ConfigError


def _has_nonpositive_weight(cell, degree):
    return bool(np.any(basix.make_quadrature(cell, degree)[1] <= 0.0))


@pytest.fixture(scope="module")
def meshes():
    return {"tetrahedron": dolfinx.mesh.create_unit_cube(MPI.COMM_WORLD, 1, 1, 1),
            "triangle": dolfinx.mesh.create_unit_square(MPI.COMM_WORLD, 1, 1)}


@pytest.mark.parametrize("cell", ["tetrahedron", "triangle"])
@pytest.mark.parametrize("degree", range(1, 9))
def test_state_is_refused_exactly_on_rules_with_a_nonpositive_weight(meshes, cell, degree):
    mesh = meshes[cell]
    if _has_nonpositive_weight(getattr(basix.CellType, cell), degree):
        with pytest.raises(ConfigError, match=rf"mesh.quadrature_degree = {degree}:"):
            QuadratureData(mesh, degree)
    else:
        q = QuadratureData(mesh, degree)
        assert np.all(q.weights > 0.0)
        assert q.weights.sum() == pytest.approx(1.0 / (2.0 if cell == "triangle" else 6.0))


def _zero_energy_modes(mesh, p, q):
    """Zero eigenvalues of the isotropic elastic stiffness of P_p displacements, q-point rule."""
    V = compat.vector_space(mesh, p, dim=mesh.geometry.dim)
    u, v = ufl.TrialFunction(V), ufl.TestFunction(V)
    dx = ufl.dx(metadata={"quadrature_degree": q, "quadrature_scheme": "default"})
    eps = lambda w: ufl.sym(ufl.grad(w))  # noqa: E731
    A = fem.petsc.assemble_matrix(fem.form(
        (2.0 * ufl.inner(eps(u), eps(v)) + ufl.div(u) * ufl.div(v)) * dx))
    A.assemble()
    ev = np.linalg.eigvalsh(A.convert("dense").getDenseArray())
    return int(np.sum(np.abs(ev) < 1e-10 * np.abs(ev).max()))


@pytest.fixture(scope="module")
def small_meshes():
    return {"tetrahedron": dolfinx.mesh.create_unit_cube(MPI.COMM_SELF, 2, 2, 2),
            "triangle": dolfinx.mesh.create_unit_square(MPI.COMM_SELF, 4, 4)}


@pytest.mark.parametrize("cell, p, q", [("triangle", 2, 1), ("triangle", 2, 2),
                                        ("triangle", 3, 2), ("triangle", 3, 3),
                                        ("triangle", 3, 4),
                                        ("tetrahedron", 2, 1), ("tetrahedron", 2, 2)])
def test_rules_with_zero_energy_modes_are_refused(small_meshes, cell, p, q):
    """Every rule with spurious zero modes is refused, every accepted one has none; the refused
    ones are those below 2(p - 1) (P3 with the degree-3 rule on triangles happens to have no
    spurious mode, but does not integrate the stiffness exactly, and is refused too)."""
    mesh = small_meshes[cell]
    rigid = 3 if cell == "triangle" else 6
    modes = _zero_energy_modes(mesh, p, q)
    try:
        QuadratureData(mesh, q, min_degree=min_stiffness_degree(p))
        refused = False
    except ConfigError as err:
        refused = True
        assert f"mesh.quadrature_degree = {q}:" in str(err)
        assert f"use one of [{min_stiffness_degree(p)}" in str(err)
    assert refused == (q < 2 * (p - 1))
    if modes > rigid:
        assert refused, f"P{p} with degree {q} has {modes} zero modes ({rigid} rigid), accepted"
    if not refused:
        assert modes == rigid, f"P{p} with degree {q} accepted but has {modes} zero modes"


def test_the_biaxial_test_at_degree_1_stops_with_a_config_error(run_cli, tmp_path):
    out = tmp_path / "out"
    proc = run_cli(["run", "biaxial", "-o", str(out), "--quiet",
                    "--set", "mesh.size=0.25", "--set", "mesh.quadrature_degree=1"])
    assert proc.returncode == 2, proc.stdout + proc.stderr
    line = [ln for ln in proc.stderr.splitlines() if "config error" in ln]
    assert line and "zero-energy modes" in line[0] and "use 2 or more" in line[0], proc.stderr
    assert not out.exists()   # refused with the config, before any mesh or output


def test_a_cubic_displacement_needs_degree_4():
    from fenicsgran.config import load_config
    with pytest.raises(ConfigError, match=r"below 4, .* mesh.degree = 3"):
        load_config("biaxial", overrides=["mesh.degree=3", "mesh.quadrature_degree=3"])
    assert load_config("biaxial", overrides=["mesh.degree=3",
                                             "mesh.quadrature_degree=4"]).mesh.degree == 3
    with pytest.raises(ConfigError, match=r"below 2, .* mesh.degree = 2"):
        load_config("cylinder", overrides=["mesh.quadrature_degree=1"])


@pytest.mark.skipif(not _has_nonpositive_weight(basix.CellType.tetrahedron, 3),
                    reason="this basix's degree-3 tetrahedron rule has positive weights")
def test_the_solid_cylinder_at_degree_3_stops_with_a_config_error(run_cli, tmp_path):
    proc = run_cli(["run", "cylinder", "-o", str(tmp_path), "--quiet",
                    "--set", 'mesh.formulation="3d"', "--set", "mesh.size=0.25",
                    "--set", "mesh.quadrature_degree=3"])
    assert proc.returncode == 2, proc.stdout + proc.stderr
    line = [ln for ln in proc.stderr.splitlines() if "config error" in ln]
    assert line and "mesh.quadrature_degree = 3" in line[0] and "use one of [2, 4" in line[0], \
        proc.stderr
    assert not (tmp_path / "summary.json").exists() or \
        json.loads((tmp_path / "summary.json").read_text()).get("converged") is not True


@pytest.mark.parametrize("problem, degree, default", [("biaxial", 3, 4), ("biaxial", 2, 2),
                                                     ("biaxial", 1, 2), ("cylinder", 3, 4),
                                                     ("inclined_plane", 3, 4),
                                                     ("inclined_plane", 2, 3)])
def test_the_default_quadrature_degree_follows_the_displacement_degree(problem, degree, default):
    """Without a given mesh.quadrature_degree the schema's default is raised to 2(p − 1)."""
    from fenicsgran.config import load_config
    cfg = load_config(problem, overrides=[f"mesh.degree={degree}"])
    assert cfg.mesh.quadrature_degree == default
    assert cfg.mesh.quadrature_degree >= min_stiffness_degree(degree)


def test_the_usable_degrees_stay_within_the_configurations_bound(meshes):
    """basix's degree-7 and -8 tetrahedron rules have a negative weight: the usable degrees named
    stop at the bound given, not two degrees above the one refused."""
    if not _has_nonpositive_weight(basix.CellType.tetrahedron, 8):
        pytest.skip("this basix's degree-8 tetrahedron rule has positive weights")
    with pytest.raises(ConfigError) as unbounded:
        QuadratureData(meshes["tetrahedron"], 8, min_degree=2)
    assert "10]" in str(unbounded.value)
    with pytest.raises(ConfigError) as bounded:
        QuadratureData(meshes["tetrahedron"], 8, min_degree=2, max_degree=8)
    usable = str(bounded.value).rsplit("use one of ", 1)[1]
    assert max(int(d) for d in usable.strip("[]").split(",")) <= 8, usable
