# fenicsgran — build/test entry points.  Every target that runs code first runs
# `setup` (scripts/setup.sh), which installs missing Debian packages and
# creates/updates .venv; it does nothing (and prints nothing) when all is there.
#
#   make setup      install Debian packages if missing, make .venv, pip install -e .
#   make test       default suite (not heavy): scripts/test.sh       (what CI runs)
#   make test-all   everything, heavy tests included
#   make demo       mpirun -n 2 fenicsgran run biaxial -c demos/biaxial.toml -o results/biaxial
#   make bench      bench/core_scaling.py, bench/biaxial_bench.py, bench/solver_tables.py
#   make lint       ruff (line length, pyflakes, docstrings; pyproject.toml [tool.ruff])
#   make clean      remove results/, caches, build artefacts   (distclean: also .venv)
#
# Extra pytest arguments:  make test PYTEST_ARGS="-k cone -x"

SHELL := /bin/bash

VENV       := .venv
PYTHON     := $(VENV)/bin/python
PYTEST_ARGS ?=
# pytest-xdist workers of the single-process tests (auto: one per core); 0: no workers
PYTEST_WORKERS ?= auto

# mpirun command without "-n N".  Open MPI refuses to run as root unless told.
ifeq ($(shell id -u),0)
MPIRUN_ROOT_FLAG := --allow-run-as-root
else
MPIRUN_ROOT_FLAG :=
endif
MPIRUN ?= mpirun $(MPIRUN_ROOT_FLAG) --oversubscribe

# tests/conftest.py builds its mpirun command from this (split on spaces, + "-n N")
export FENICSGRAN_MPIRUN := $(MPIRUN)
export MPIRUN
# one thread per MPI rank (BLAS/OpenMP would oversubscribe 2 cores otherwise)
export OMP_NUM_THREADS := 1
# avoid Open MPI's CMA single-copy warnings/errors in containers without ptrace
export OMPI_MCA_btl_vader_single_copy_mechanism ?= none

.PHONY: setup test test-all demo bench bench-quick lint clean distclean

# ruff is the one tool taken from PyPI (pinned); scripts/setup.sh installs it into .venv
RUFF := $(VENV)/bin/ruff

setup:
	@bash scripts/setup.sh

# scripts/test.sh: the single-process tests on PYTEST_WORKERS xdist workers, then the tests
# that start mpirun one at a time; nothing collected in both phases fails (exit code 5).
test: setup lint
	bash scripts/test.sh $(PYTHON) "not heavy" $(PYTEST_WORKERS) $(PYTEST_ARGS)

lint: setup
	$(RUFF) check fenicsgran geometries tests bench demos

test-all: setup
	bash scripts/test.sh $(PYTHON) "heavy or not heavy" $(PYTEST_WORKERS) $(PYTEST_ARGS)

demo: setup
	$(MPIRUN) -n 2 $(VENV)/bin/fenicsgran run biaxial -c demos/biaxial.toml -o results/biaxial

bench: setup
	$(PYTHON) bench/core_scaling.py --json results/bench/core_scaling.json
	$(PYTHON) bench/biaxial_bench.py --json results/bench/biaxial_bench.json
	$(PYTHON) bench/solver_tables.py --series 2d,3d --reuse

bench-quick: setup
	$(PYTHON) bench/solver_tables.py --series quick --outdir results/bench-quick

clean:
	rm -rf results/ build/ dist/ .pytest_cache/ *.egg-info
	find . -path ./$(VENV) -prune -o -name __pycache__ -type d -prune -exec rm -rf {} +

distclean: clean
	rm -rf $(VENV)
