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


def create_mesh(build, comm=MPI.COMM_WORLD, gdim: int = 2, msh_file: str | None = None,
                required_facets: dict | None = None, **kwargs):
    """Run ``build(model, **kwargs)`` on rank 0 (or read ``msh_file``): mesh, cell, facet tags.

    A ``msh_file`` that gmsh cannot read, or that lacks one of the facet groups
    ``required_facets`` ({tag: name}), raises :class:`fenicsgran.schema.ConfigError`
    (one line naming ``mesh.file``) on every rank — no rank is left waiting.
    """
    gmsh = _import_keeping_sigint()
    from fenicsgran import compat
    from fenicsgran.schema import ConfigError

    problem = None
    if comm.rank == 0:
        _initialize_keeping_sigint(gmsh)
        gmsh.option.setNumber("General.Terminal", 0)
        gmsh.model.add("fenicsgran")
        if msh_file is not None:
            problem = _read_msh(gmsh, msh_file, gdim, required_facets or {})
        else:
            build(gmsh.model, **kwargs)
    if msh_file is not None:
        problem = comm.bcast(problem, root=0)
        if problem:
            if comm.rank == 0:
                gmsh.finalize()
            raise ConfigError(f"mesh.file = {msh_file!r} {problem}")
    mesh, cell_tags, facet_tags = compat.model_to_mesh(gmsh.model, comm, 0, gdim)
    if comm.rank == 0:
        gmsh.finalize()
    return mesh, cell_tags, facet_tags


def _import_keeping_sigint():
    """``import gmsh``, with the SIGINT handler of the run kept.

    Debian 12's gmsh 4.8 sets SIGINT to the default action when its module is imported (and
    only ``finalize`` puts the earlier handler back): imported after
    :func:`fenicsgran.interrupt.install`, Ctrl-C during the mesh build killed the run at once
    (exit 130, nothing written; on 2 ranks the whole job) instead of stopping it in order.
    """
    import signal
    import threading

    main = threading.current_thread() is threading.main_thread()
    handler = signal.getsignal(signal.SIGINT) if main else None
    import gmsh

    if main and handler is not None:
        signal.signal(signal.SIGINT, handler)
    return gmsh


def _initialize_keeping_sigint(gmsh) -> None:
    """``gmsh.initialize()``, with the SIGINT handler of the run kept.

    gmsh ≥ 4.11 (Debian 13: 4.13) sets SIGINT to the default action in ``initialize`` and,
    through a missing ``global``, never restores it in ``finalize``: Ctrl-C, or SIGINT to one
    rank, then killed the process at once instead of the orderly stop of
    :mod:`fenicsgran.interrupt` (no summary.json, the other ranks killed by mpirun).
    """
    import signal
    import threading

    main = threading.current_thread() is threading.main_thread()
    handler = signal.getsignal(signal.SIGINT) if main else None
    gmsh.initialize()
    if main and handler is not None:
        signal.signal(signal.SIGINT, handler)


def _read_msh(gmsh, path: str, gdim: int, required_facets: dict) -> str | None:
    """Open a .msh file in gmsh (rank 0); what is wrong with it as one phrase, or None."""
    if os.path.isdir(path):
        return "is a directory, not a .msh file"
    if not os.path.isfile(path):
        return "does not exist"
    try:
        gmsh.open(path)
    except Exception as e:   # gmsh raises a bare Exception (its own message) on a bad file
        return f"cannot be read by gmsh ({str(e).splitlines()[0] if str(e) else 'not a mesh file'})"
    groups = gmsh.model.getPhysicalGroups()
    if not any(dim == gdim for dim, _ in groups):
        return f"has no physical group of cells (dimension {gdim})"
    facets = {tag for dim, tag in groups if dim == gdim - 1}
    missing = [f"{name} ({tag})" for tag, name in sorted(required_facets.items())
               if tag not in facets]
    if missing:
        return f"lacks the physical facet groups {', '.join(missing)}"
    return None
