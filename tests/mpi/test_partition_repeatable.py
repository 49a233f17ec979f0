"""A parallel run is repeatable: two 2-rank runs distribute the same mesh in the same way.

dolfinx partitions the mesh with PT-SCOTCH; SCOTCH 7 uses threads by default, and a threaded
partition changes from run to run (measured on the 3D cylinder, 10k cells: three 2-rank runs,
three different partitions, and with them different AMG hierarchies, Krylov counts and last
digits).  ``import fenicsgran`` sets one SCOTCH thread per rank (``SCOTCH_PTHREAD_NUMBER``).
"""
import os
import subprocess

import pytest

SCRIPT = """
import hashlib
from mpi4py import MPI
import gmsh
import numpy as np
import fenicsgran  # noqa: F401  (sets the partitioner's threads)
from fenicsgran import compat
from geometries.cylinder import triaxial_cylinder

comm = MPI.COMM_WORLD
gmsh.initialize()
gmsh.option.setNumber("General.Terminal", 0)
if comm.rank == 0:
    triaxial_cylinder(gmsh.model, mesh_size=0.09)
mesh, _, _ = compat.model_to_mesh(gmsh.model, comm, 0, 3)
owned = mesh.topology.index_map(3).size_local
digest = hashlib.md5(np.ascontiguousarray(mesh.geometry.x).tobytes()).hexdigest()
lines = comm.gather(f"rank {comm.rank}: {owned} owned cells, geometry {digest}", root=0)
if comm.rank == 0:
    print("\\n".join(lines))
"""


@pytest.mark.mpi
def test_two_runs_on_two_ranks_partition_the_mesh_alike(mpirun_cmd, python_exe, tmp_path):
    script = tmp_path / "partition.py"
    script.write_text(SCRIPT)
    env = {k: v for k, v in os.environ.items() if k != "SCOTCH_PTHREAD_NUMBER"}
    env["OMP_NUM_THREADS"] = "1"
    outputs = []
    for _ in range(2):
        proc = subprocess.run([*mpirun_cmd, "2", python_exe, str(script)], env=env,
                              capture_output=True, text=True, timeout=300)
        assert proc.returncode == 0, proc.stdout + proc.stderr
        outputs.append(proc.stdout.strip())
    assert len(outputs[0].splitlines()) == 2, outputs[0]
    assert outputs[0] == outputs[1]
