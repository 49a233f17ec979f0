"""gmsh geometry builders: one plain function per shape, named physical groups.

Each builder takes a ``gmsh.model`` (initialised by the caller on one rank),
adds the geometry, its physical groups (tags are the named constants of the
builder's module) and the mesh, and returns the model.  :func:`create_mesh`
turns a model (or a ``.msh`` file) into a distributed dolfinx mesh with cell
and facet tags.
"""
from __future__ import annotations

import os

from mpi4py import MPI


def create_mesh(build, comm=MPI.COMM_WORLD, gdim: int = 2, msh_file: str | None = None, **kwargs):
    """Run ``build(model, **kwargs)`` on rank 0 (or read ``msh_file``) -> (mesh, cell_tags, facet_tags)."""
    import gmsh
    from fenicsgran import compat

    if comm.rank == 0:
        gmsh.initialize()
        gmsh.option.setNumber("General.Terminal", 0)
        gmsh.model.add("fenicsgran")
        if msh_file is not None:
            if not os.path.isfile(msh_file):
                raise FileNotFoundError(msh_file)
            gmsh.open(msh_file)
        else:
            build(gmsh.model, **kwargs)
    mesh, cell_tags, facet_tags = compat.model_to_mesh(gmsh.model, comm, 0, gdim)
    if comm.rank == 0:
        gmsh.finalize()
    return mesh, cell_tags, facet_tags
