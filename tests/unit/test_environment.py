"""What the run logs of its linear algebra, and one BLAS thread per process."""

import json
import os
import subprocess
import sys

from fenicsgran import environment


def test_blas_warning_names_the_slow_cases():
    """The reference BLAS and a threaded OpenBLAS on more than one thread are warned about; a
    serial OpenBLAS, or a threaded one on one thread, is not."""
    assert "reference BLAS" in environment.blas_warning({"blas": "reference"})
    threaded = environment.blas_warning({"blas": "openblas-pthread", "blas_threads": 2})
    assert "OPENBLAS_NUM_THREADS=1" in threaded and "2 threads" in threaded
    assert environment.blas_warning({"blas": "openblas-pthread", "blas_threads": 1}) is None
    assert environment.blas_warning({"blas": "openblas-serial", "blas_threads": 1}) is None
    assert environment.blas_warning({"blas": "mkl", "blas_threads": None}) is None


def _probe(env):
    """linear_algebra_info() and OPENBLAS_NUM_THREADS of a fresh process that imports
    fenicsgran first, as ``fenicsgran run`` does."""
    code = ("import os, json, fenicsgran; from fenicsgran import environment; "
            "info = environment.linear_algebra_info(); "
            "print(json.dumps([os.environ.get('OPENBLAS_NUM_THREADS'), info]))")
    out = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True,
                         check=True, timeout=120)
    return json.loads(out.stdout.strip().splitlines()[-1])


def test_fenicsgran_runs_openblas_on_one_thread_unless_told_otherwise():
    """Importing fenicsgran pins OpenBLAS to one thread per process (Debian 13's threaded
    OpenBLAS would otherwise start one per core in every MPI rank); a user's value is kept."""
    env = {k: v for k, v in os.environ.items() if k not in ("OPENBLAS_NUM_THREADS",
                                                            "OMP_NUM_THREADS")}
    pinned, info = _probe(env)
    assert pinned == "1"
    if info["blas"].startswith("openblas"):
        assert info["blas_threads"] == 1, info
    kept, _ = _probe({**env, "OPENBLAS_NUM_THREADS": "2"})
    assert kept == "2"


def test_the_blas_is_the_one_libblas_resolves_to():
    """Debian's libblas.so.3 and liblapack.so.3 alternatives are set apart: the reference BLAS
    beside OpenBLAS's LAPACK was reported as OpenBLAS (any "openblas" in a mapped path),
    although PETSc and MUMPS bind dgemm in the reference libblas."""
    ref = "/usr/lib/x86_64-linux-gnu/blas/libblas.so.3.11.0"
    lapack = "/usr/lib/x86_64-linux-gnu/openblas-serial/liblapack.so.3"
    assert environment._blas_kind([ref, lapack]) == "reference"
    serial = "/usr/lib/x86_64-linux-gnu/openblas-serial/libblas.so.3"
    assert environment._blas_kind([serial, lapack]) == "openblas-serial"
    assert environment._blas_kind(["/opt/lib/libopenblas.so.0"]) == "openblas"   # linked directly
