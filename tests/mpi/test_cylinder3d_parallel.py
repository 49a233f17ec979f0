"""2 MPI ranks reproduce the serial 3D cylinder through its peak (1e-6 relative) with
``elastic_amg`` (FGMRES preconditioned by the AMG of the elastic stiffness, the 3D path of
``auto`` above ``solver.auto_direct_max_dofs_3d``; MUMPS on 2 ranks is checked in 2D by
test_biaxial_parallel.py).

Solid cylinder on coarse tetrahedra (7k dofs, P2), lateral weak cube, constant-angle cone with
adhesion softening (φ = 35°, ψ = 5°, H = 100 kPa, h_s = 12 MPa): the run goes through first
yield and the peak into softening.  The inexact Krylov solve (rtol 1e-4) is not the same
iteration on 1 and 2 ranks (the AMG hierarchy depends on the partition), so agreement needs the
same converged states, not the same iterates.
"""
import json

import pytest

ARGS = ["run", "cylinder", "--quiet",
        "--set", "mesh.formulation=3d", "--set", "mesh.size=0.2",
        "--set", "mesh.weak_zone_size=0.2", "--set", "mesh.weak_zone_at=lateral",
        "--set", "material.variant=constant_angles", "--set", "material.phi_deg=35",
        "--set", "material.psi_deg=5", "--set", "material.H=100e3",
        "--set", "material.softening=1.2e7", "--set", "material.viscosity=1e7",
        "--set", "loading.axial_strain=0.014", "--set", "loading.steps=35",
        "--set", "output.xdmf_every=0"]
SOLVER = "elastic_amg"


@pytest.mark.mpi
def test_two_ranks_give_the_serial_3d_peak(run_cli, mpirun_cmd, tmp_path):
    runs = {}
    for n in (1, 2):
        out = tmp_path / f"np{n}"
        proc = run_cli(ARGS + ["--set", f"solver.linear_solver={SOLVER}", "-o", str(out)],
                       nprocs=n)
        assert proc.returncode == 0, proc.stdout + proc.stderr
        runs[n] = json.loads((out / "summary.json").read_text())
        if n == 2:  # a warning about the collective outcome is said once, not once per rank
            warnings = [line.split(" ", 1)[1] for line in (proc.stdout + proc.stderr).splitlines()
                        if " WARNING " in line]
            assert any("onset taken at the peak" in w for w in warnings), warnings
            assert len(warnings) == len(set(warnings)), warnings
    s, p = runs[1], runs[2]
    assert (s["mpi_ranks"], p["mpi_ranks"]) == (1, 2)
    assert s["linear_solver"] == p["linear_solver"] == SOLVER
    assert s["mesh"] == p["mesh"]
    assert s["converged"] and p["converged"]
    rs, rp = s["results"], p["results"]
    # the run went through the peak: the peak lies before the end
    assert rs["peak_axial_strain"] < 0.014 * (1 - 1e-6)
    assert rp["peak_axial_stress"] == pytest.approx(rs["peak_axial_stress"], rel=1e-6)
    assert rp["peak_axial_strain"] == pytest.approx(rs["peak_axial_strain"], rel=1e-9)
    assert rp["onset"]["N"] == pytest.approx(rs["onset"]["N"], abs=1e-3)


@pytest.mark.heavy
@pytest.mark.mpi
def test_two_ranks_give_the_serial_planar_band(run_cli, tmp_path, band_3d_config):
    """The band case of ``demos/cylinder_band_3d.toml`` (124,491 dofs, 176 steps; about 7 min
    serial, 4 min on 2 ranks): the same peak, the same planar band."""
    runs = {}
    for n in (1, 2):
        out = tmp_path / f"np{n}"
        proc = run_cli(["run", "cylinder", "-c", str(band_3d_config), "--quiet", "-o", str(out)],
                       nprocs=n, timeout=1800)
        assert proc.returncode == 0, proc.stdout + proc.stderr
        runs[n] = json.loads((out / "summary.json").read_text())
    rs, rp = runs[1]["results"], runs[2]["results"]
    assert rs["band_shape"] == rp["band_shape"] == "planar"
    assert rp["peak_axial_stress"] == pytest.approx(rs["peak_axial_stress"], rel=1e-6)
    assert rp["band_inclination_deg"] == pytest.approx(rs["band_inclination_deg"], abs=1e-3)
