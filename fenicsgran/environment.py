"""Which linear-algebra libraries this process runs on: BLAS/LAPACK, PETSc, MUMPS.

Debian's dolfinx links PETSc and MUMPS against the generic ``libblas.so.3``,
which is the reference BLAS unless an optimized one (``libopenblas0-serial``,
installed by ``scripts/setup.sh``) provides it through update-alternatives (Debian 13's
dolfinx pulls the threaded ``libopenblas0-pthread``, which ``fenicsgran`` runs on one thread
per process).
The reference BLAS makes factorizations several times slower, so runs log
what they got and the benchmarks warn about the reference one.  Read from the
shared objects mapped into the process (Linux ``/proc/self/maps``).
"""

from __future__ import annotations

import os
import re


def _mapped_libraries() -> list:
    try:
        with open("/proc/self/maps") as fh:
            paths = {line.split()[-1] for line in fh if "/" in line}
    except OSError:  # not Linux: nothing to tell
        return []
    return sorted(p for p in paths if p.startswith("/"))


def _blas_kind(paths: list) -> str:
    """The BLAS kind of the mapped libraries ``paths``: from the generic ``libblas.so`` the
    process resolved when one is mapped (PETSc and MUMPS bind ``dgemm`` there: an OpenBLAS
    ``liblapack.so`` beside the reference ``libblas.so``, the two alternatives being set apart,
    is still the reference BLAS), else from any BLAS library mapped."""
    generic = [p for p in paths if re.search(r"/libblas\.so", p)]
    names = " ".join(generic or paths)
    if "openblas" in names:
        return (
            "openblas-serial"
            if "openblas-serial" in names
            else "openblas-pthread"
            if "openblas-pthread" in names
            else "openblas-openmp"
            if "openblas-openmp" in names
            else "openblas"
        )
    if re.search(r"libmkl", names):
        return "mkl"
    if re.search(r"blis", names):
        return "blis"
    if re.search(r"/blas/libblas\.so", names):
        return "reference"
    return "unknown"


def _openblas_threads(path: str | None) -> int | None:
    """The threads OpenBLAS runs a call on (``openblas_get_num_threads``); None for another
    BLAS or when the library cannot be asked."""
    if not path or "openblas" not in path:
        return None
    import ctypes

    try:
        return int(ctypes.CDLL(path).openblas_get_num_threads())
    except (OSError, AttributeError):
        return None


def linear_algebra_info() -> dict:
    """``{"blas", "blas_library", "blas_threads", "petsc", "mumps"}``: the BLAS kind
    (``openblas-serial``, ``reference``, ...), the mapped libblas path, OpenBLAS's threads per
    process (None for another BLAS), PETSc's version and MUMPS's (from its library)."""
    from petsc4py import PETSc  # maps PETSc, MUMPS and the BLAS into the process

    paths = _mapped_libraries()
    blas = next((p for p in paths if re.search(r"libblas\.so|libopenblas", p)), None)
    mumps = next(
        (
            re.search(r"libdmumps-([\d.]+)\.so", os.path.basename(p))
            for p in paths
            if "libdmumps" in p
        ),
        None,
    )
    return {
        "blas": _blas_kind(paths),
        "blas_library": blas,
        "blas_threads": _openblas_threads(blas),
        "petsc": ".".join(str(v) for v in PETSc.Sys.getVersion()),
        "mumps": mumps.group(1)
        if mumps
        else ("yes" if PETSc.Sys.hasExternalPackage("mumps") else None),
    }


def blas_warning(info: dict) -> str | None:
    """A warning text when the BLAS slows the run down (else None): the reference BLAS, or a
    threaded OpenBLAS running more than one thread in each process (its threads compete with
    the MPI ranks for the cores)."""
    if info.get("blas") == "reference":
        return (
            "the reference BLAS is active (slow factorizations, 2-5x): install "
            "libopenblas0-serial (scripts/setup.sh does) so that update-alternatives points "
            "libblas.so.3 at OpenBLAS"
        )
    threads = info.get("blas_threads")
    if threads is not None and threads > 1:
        return (
            f"OpenBLAS runs {threads} threads in each process ({info.get('blas')}): with MPI "
            "ranks they compete for the cores; set OPENBLAS_NUM_THREADS=1 (fenicsgran does, "
            "unless it was set, or numpy was imported first)"
        )
    return None


def unused_petsc_options() -> list:
    """Names (with the leading dash) of the options in PETSc's database that nothing has read.

    Read through PETSc's ``PetscOptionsLeftGet`` (petsc4py has no binding for it);
    an empty list when the library cannot be reached.
    """
    import ctypes
    from petsc4py import PETSc  # noqa: F401  (loads the library)

    path = next(
        (p for p in _mapped_libraries() if re.search(r"libpetsc[^/]*\.so", os.path.basename(p))),
        None,
    )
    if path is None:
        return []
    try:
        lib = ctypes.CDLL(path)
        n = ctypes.c_int(0)
        names = ctypes.POINTER(ctypes.c_char_p)()
        values = ctypes.POINTER(ctypes.c_char_p)()
        if lib.PetscOptionsLeftGet(
            None, ctypes.byref(n), ctypes.byref(names), ctypes.byref(values)
        ):
            return []
        out = ["-" + names[i].decode() for i in range(n.value)]
        lib.PetscOptionsLeftRestore(
            None, ctypes.byref(n), ctypes.byref(names), ctypes.byref(values)
        )
        return out
    except (OSError, AttributeError):
        return []
