"""fenicsgran: a FEniCSx solver for dry granular materials with viscoplastic regularization."""

import os as _os

# dolfinx distributes a mesh with PT-SCOTCH, and SCOTCH 7 partitions with threads by default:
# a threaded partition changes from run to run (so do the parallel AMG hierarchy, the Krylov
# counts and the last digits of a parallel run), and its threads compete with the MPI ranks for
# the cores.  One thread per rank makes a parallel run repeatable.  Read at each partition, so
# setting it here is in time even when dolfinx was imported first; a value the user set wins.
_os.environ.setdefault("SCOTCH_PTHREAD_NUMBER", "1")

# One BLAS thread per MPI rank.  Debian 13's dolfinx pulls the threaded OpenBLAS
# (libopenblas0-pthread, the libblas.so.3 alternative of highest priority), which starts one
# thread per core in every rank, so that two ranks on two cores run four threads.  Read when
# OpenBLAS loads: in time for ``fenicsgran run`` and the demos (which import fenicsgran before
# numpy), not for a script that imported numpy first.  A value the user set wins.
_os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")
