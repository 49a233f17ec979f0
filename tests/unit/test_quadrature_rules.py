"""Quadrature-point state refuses a rule with a weight <= 0 (a config error, not a wrong run).

basix 0.5's 'default' tetrahedron rule of degree 3 is Keast's 5-point rule, whose centre weight
is -2/15 of the cell: plastic state there would dissipate with the wrong sign.  Which degrees
are refused is read from basix itself, so the test holds on other basix versions too.
"""
import json

import basix
import dolfinx.mesh
import numpy as np
import pytest
from mpi4py import MPI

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


@pytest.mark.skipif(not _has_nonpositive_weight(basix.CellType.tetrahedron, 3),
                    reason="this basix's degree-3 tetrahedron rule has positive weights")
def test_the_solid_cylinder_at_degree_3_stops_with_a_config_error(run_cli, tmp_path):
    proc = run_cli(["run", "cylinder", "-o", str(tmp_path), "--quiet",
                    "--set", 'mesh.formulation="3d"', "--set", "mesh.size=0.25",
                    "--set", "mesh.quadrature_degree=3"])
    assert proc.returncode == 2, proc.stdout + proc.stderr
    line = [ln for ln in proc.stderr.splitlines() if "config error" in ln]
    assert line and "mesh.quadrature_degree = 3" in line[0] and "[1, 2, 4" in line[0], proc.stderr
    assert not (tmp_path / "summary.json").exists() or \
        json.loads((tmp_path / "summary.json").read_text()).get("converged") is not True
