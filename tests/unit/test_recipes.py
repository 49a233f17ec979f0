"""The recipes of docs/architecture.md run as written: a new model and a new problem, checked
against the closed form of the worked example (a plane-strain elastic block,
σ_yy = −E ε/(1 − ν²))."""
import json
import re
from pathlib import Path

import pytest
from mpi4py import MPI

DOC = Path(__file__).resolve().parents[2] / "docs" / "architecture.md"


def recipe_namespace():
    """Execute the python blocks of the recipes, in order, in one namespace."""
    blocks = re.findall(r"```python\n(.*?)```", DOC.read_text(), flags=re.S)
    assert len(blocks) == 2, "the architecture page should hold the two recipe blocks"
    ns = {}
    for code in blocks:
        exec(compile(code, str(DOC), "exec"), ns)
    return ns


def test_recipe_model_and_problem_run_and_match_the_closed_form(tmp_path):
    from fenicsgran import registry
    from fenicsgran.config import load_config
    from fenicsgran.run import execute
    before = (dict(registry.MODELS), dict(registry.PROBLEMS))
    try:
        recipe_namespace()
        assert "hooke" in registry.MODELS and "block" in registry.PROBLEMS
        E, nu, strain = 40.0e6, 0.25, 2e-3
        cfg = load_config("block", overrides=[f"material.E={E}", f"material.nu={nu}",
                                              f"loading.strain={strain}", "output.plots=false"])
        summary = execute(cfg, str(tmp_path), MPI.COMM_WORLD)
        assert summary["converged"] and summary["steps"] == 2
        expected = E * strain / (1 - nu**2)
        assert summary["results"]["axial_stress"] == pytest.approx(expected, rel=1e-9)
        written = json.loads((tmp_path / "summary.json").read_text())
        assert written["results"]["axial_stress"] == pytest.approx(expected, rel=1e-9)
    finally:
        registry.MODELS.clear(), registry.MODELS.update(before[0])
        registry.PROBLEMS.clear(), registry.PROBLEMS.update(before[1])


def test_register_refuses_what_is_not_a_model_or_a_problem():
    from fenicsgran import registry
    with pytest.raises(TypeError):
        registry.register_model(dict)


def test_config_imports_no_problem_and_no_material(python_exe):
    import subprocess
    code = ("import sys, fenicsgran.config; "
            "print(sorted(m for m in sys.modules if m.startswith('fenicsgran')))")
    out = subprocess.run([python_exe, "-c", code], capture_output=True, text=True,
                         check=True).stdout
    loaded = eval(out)
    assert not [m for m in loaded
                if m.startswith(("fenicsgran.problems", "fenicsgran.materials"))], loaded
