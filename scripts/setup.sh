#!/usr/bin/env bash
# Install what fenicsgran needs on a Debian machine (12 "bookworm": dolfinx 0.5;
# 13 "trixie": dolfinx 0.9) and create/update the project venv .venv.
#
#  * Debian packages: installed only when missing (checked with dpkg-query, so a
#    machine that has them does no network work); apt-get update runs first
#    only then.  Works as root or through sudo.
#  * .venv: made from /usr/bin/python3 with --system-site-packages (dolfinx
#    lives in Debian's site-packages, which a pyenv/conda python cannot see),
#    then `pip install --no-build-isolation --no-deps --no-index -e .`
#    (no PyPI downloads).  Redone only when pyproject.toml is newer than the
#    stamp file, or when the venv is missing or was made from another python.
#
# Quiet when there is nothing to do.  Environment knobs:
#   BASE_PYTHON   interpreter the venv is made from   (default /usr/bin/python3)
#   VENV          venv directory                      (default .venv)
set -euo pipefail

cd "$(dirname "${BASH_SOURCE[0]}")/.."

BASE_PYTHON=${BASE_PYTHON:-/usr/bin/python3}
VENV=${VENV:-.venv}
STAMP="$VENV/.fenicsgran-installed"

# python3-wheel: setuptools 66's PEP 660 editable build imports `wheel`.
# libopenblas0-serial: Debian 12's dolfinx pulls the reference BLAS; the serial
# OpenBLAS (one thread per MPI rank) registers itself as the libblas.so.3 and
# liblapack.so.3 alternative with a higher priority, so MUMPS, PETSc and numpy
# pick it up with no further step (2.3-5.4x faster factorizations measured).
# Debian 13's dolfinx pulls the threaded libopenblas0-pthread, whose alternative
# (priority 100) stays above the serial one's (90): there `import fenicsgran` pins
# it to one thread per process (OPENBLAS_NUM_THREADS=1 unless set), and every run
# logs the BLAS and its threads (fenicsgran.environment).
PKGS=(
    python3-dolfinx
    python3-gmsh
    python3-pytest
    python3-pytest-xdist
    python3-matplotlib
    python3-scipy
    python3-venv
    python3-wheel
    openmpi-bin
    libopenblas0-serial
    python3-h5py
)

say() { echo "setup: $*"; }
die() { echo "setup: error: $*" >&2; exit 1; }

# ---------------------------------------------------------------- Debian packages
command -v dpkg-query >/dev/null 2>&1 \
    || die "dpkg-query not found: this script expects a Debian machine (12 or 13)"

missing=()
for pkg in "${PKGS[@]}"; do
    status=$(dpkg-query -W -f='${Status}' "$pkg" 2>/dev/null || true)
    [[ $status == "install ok installed" ]] || missing+=("$pkg")
done

if ((${#missing[@]})); then
    if [[ $(id -u) -eq 0 ]]; then
        SUDO=()
    elif command -v sudo >/dev/null 2>&1; then
        SUDO=(sudo)
    else
        die "missing Debian packages (${missing[*]}); run as root or install sudo"
    fi
    say "installing Debian packages: ${missing[*]}"
    say "apt-get update"
    "${SUDO[@]}" env DEBIAN_FRONTEND=noninteractive apt-get update -qq
    "${SUDO[@]}" env DEBIAN_FRONTEND=noninteractive \
        apt-get install -y -q -o Dpkg::Use-Pty=0 "${missing[@]}" </dev/null
fi

# ---------------------------------------------------------------- venv
[[ -x $BASE_PYTHON ]] || die "$BASE_PYTHON not found (needed to make $VENV)"

venv_ok() {
    # exists, runs, was made from BASE_PYTHON's directory, sees system site-packages
    [[ -x $VENV/bin/python && -f $VENV/pyvenv.cfg ]] || return 1
    "$VENV/bin/python" -c 'pass' >/dev/null 2>&1 || return 1
    grep -Eq '^include-system-site-packages *= *true' "$VENV/pyvenv.cfg" || return 1
    local home
    home=$(sed -n 's/^home *= *//p' "$VENV/pyvenv.cfg")
    [[ $home == "$(dirname "$BASE_PYTHON")" ]] || return 1
}

if ! venv_ok; then
    if [[ -e $VENV ]]; then
        say "removing unusable $VENV (not made from $BASE_PYTHON with --system-site-packages)"
        rm -rf "$VENV"
    fi
    say "creating $VENV from $BASE_PYTHON (--system-site-packages)"
    "$BASE_PYTHON" -m venv --system-site-packages "$VENV"
fi

if [[ ! -f $STAMP || pyproject.toml -nt $STAMP ]]; then
    "$VENV/bin/python" -c 'import dolfinx' 2>/dev/null \
        || die "$VENV/bin/python cannot import dolfinx (is python3-dolfinx installed for $BASE_PYTHON?)"
    say "installing fenicsgran into $VENV (pip install --no-build-isolation --no-deps -e .)"
    rm -f "$STAMP"
    PIP_DISABLE_PIP_VERSION_CHECK=1 "$VENV/bin/python" -m pip install -q \
        --no-build-isolation --no-deps --no-index -e .
    touch "$STAMP"
    "$VENV/bin/python" -c 'import dolfinx; print("setup: ready: dolfinx", dolfinx.__version__)'
fi

# ---------------------------------------------------------------- lint tool
# ruff (pinned; the one tool taken from PyPI): `make lint`, which `make test` runs first.
RUFF_VERSION=0.17.7
if ! "$VENV/bin/ruff" --version 2>/dev/null | grep -qx "ruff $RUFF_VERSION"; then
    say "installing ruff $RUFF_VERSION into $VENV (PyPI)"
    PIP_DISABLE_PIP_VERSION_CHECK=1 "$VENV/bin/python" -m pip install -q "ruff==$RUFF_VERSION" \
        || die "could not install ruff $RUFF_VERSION from PyPI (needed by make lint / make test)"
fi
