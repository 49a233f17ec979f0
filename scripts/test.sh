#!/usr/bin/env bash
# Run the test suite in two phases (called by `make test` / `make test-all`):
#   1. the single-process tests, spread over pytest-xdist workers (one per core);
#   2. the tests that start mpirun (marker `mpi`), one at a time, so that their
#      ranks have the cores to themselves (a third busy process on two cores
#      slows a 2-rank run about twice).
# Each phase lists its slowest tests (--durations), to keep the default suite's time in view.
# usage: scripts/test.sh PYTHON MARK_EXPRESSION WORKERS [pytest arguments...]
# Exit status: the first failing phase's.  pytest's 5 ("no tests collected")
# is accepted for one phase (a -k selection may leave only serial or only MPI
# tests) but fails when both phases collect nothing.
set -uo pipefail
py=$1 mark=$2 workers=$3
shift 3
"$py" -m pytest -m "($mark) and not mpi" -n "$workers" --durations=15 "$@"
serial=$?
"$py" -m pytest -m "($mark) and mpi" --durations=10 "$@"
mpi=$?
if [ "$serial" -eq 5 ] && [ "$mpi" -eq 5 ]; then
    echo "test.sh: no test was collected" >&2
    exit 5
fi
for rc in "$serial" "$mpi"; do
    if [ "$rc" -ne 0 ] && [ "$rc" -ne 5 ]; then exit "$rc"; fi
done
exit 0
