"""2 MPI ranks reproduce the serial biaxial run: peak stress (1e-6 relative), band (±0.5°).

Both runs go through ``python -m mpi4py -m fenicsgran`` (see conftest): an
exception on one rank aborts both, and a timeout kills the process group.
"""
import json

import numpy as np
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
    _assert_same_fields(tmp_path / "np1" / "biaxial.h5", tmp_path / "np2" / "biaxial.h5")


def _last_fields(h5_path):
    """{field: values at the last write, in an order fixed by the geometry}: cell fields sorted
    by cell centroid, nodal ones by node position, so that two partitions compare."""
    import h5py

    with h5py.File(h5_path, "r") as h5:
        x = h5["Mesh/mesh/geometry"][()]
        cells = h5["Mesh/mesh/topology"][()]
        by_cell = np.lexsort(x[cells].mean(axis=1).T[::-1])
        by_node = np.lexsort(x.T[::-1])
        out = {}
        for name, steps in h5["Function"].items():
            last = steps[sorted(steps, key=float)[-1]][()]
            order = by_cell if len(last) == len(cells) else by_node
            out[name] = (len(last) == len(cells), last[order])
    return out


def _assert_same_fields(serial_h5, parallel_h5):
    """Every field of the XDMF, cell averages included, is the same on 1 and 2 ranks (the 3×3
    stress of a 2D mesh used to be written as vertex samples, which took the value of whichever
    neighbouring cell came last: up to 242 Pa apart between the partitions)."""
    serial, parallel = _last_fields(serial_h5), _last_fields(parallel_h5)
    assert serial.keys() == parallel.keys()
    assert {"stress_xx", "stress_yy", "stress_zz", "stress_xy"} <= serial.keys()
    for name, (cellwise, values) in serial.items():
        if name.startswith("stress"):
            assert cellwise, f"{name} is not written as cell data"
        scale = max(float(np.abs(values).max()), 1e-30)
        assert np.abs(parallel[name][1] - values).max() <= 1e-6 * scale, name
