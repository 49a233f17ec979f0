"""2 MPI ranks reproduce the serial biaxial run: peak stress (1e-6 relative), band (±0.5°).

Both runs go through ``python -m mpi4py -m fenicsgran`` (see conftest): an
exception on one rank aborts both, and a timeout kills the process group.
"""
import json

import pytest

ARGS = ["run", "biaxial", "--quiet",
        "--set", "material.variant=constant_angles", "--set", "material.phi_deg=35",
        "--set", "material.psi_deg=5", "--set", "material.H=50e3", "--set",
        "material.softening=2e6",
        "--set", "mesh.size=0.05", "--set", "loading.axial_strain=0.009", "--set",
        "loading.steps=30",
        "--set", "output.xdmf_every=10"]


@pytest.mark.mpi
def test_two_ranks_give_the_serial_answer(run_cli, mpirun_cmd, tmp_path):
    results = {}
    for n in (1, 2):
        out = tmp_path / f"np{n}"
        proc = run_cli(ARGS + ["-o", str(out)], nprocs=n)
        assert proc.returncode == 0, proc.stdout + proc.stderr
        results[n] = json.loads((out / "summary.json").read_text())
    s, p = results[1], results[2]
    assert p["mpi_ranks"] == 2 and s["mpi_ranks"] == 1
    assert s["mesh"] == p["mesh"]
    assert p["results"]["peak_axial_stress"] == pytest.approx(s["results"]["peak_axial_stress"],
                                                              rel=1e-6)
    assert s["results"]["band_inclination_deg"] is not None
    # the same to 1e-12° (2026-12-21); 0.05° allows a tie of the 0.02° scan to fall either way
    assert abs(p["results"]["band_inclination_deg"] - s["results"]["band_inclination_deg"]) <= 0.05
    assert s["steps"] == p["steps"]
    # the acceptance run: 2 ranks, non-default parameters, band within 2.5° of Rudnicki–Rice
    rr = p["results"]["predicted_inclination_deg"]["rudnicki_rice"]
    assert abs(p["results"]["band_inclination_deg"]
               - rr) <= 2.5, (p["results"]["band_inclination_deg"], rr)
    # the parallel run wrote a readable XDMF/HDF5 pair
    assert ((tmp_path / "np2" / "biaxial.xdmf").exists()
            and (tmp_path / "np2" / "biaxial.h5").exists())
