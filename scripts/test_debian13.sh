#!/usr/bin/env bash
# Run the default test suite on Debian 13 "trixie" (dolfinx 0.9, PETSc 3.22, Open MPI 5,
# gmsh 4.13) from a Debian 12 machine: a debootstrap chroot, the committed HEAD cloned into
# it, `make test` there.  Needs root and the network to Debian's mirror; takes about 15 min
# the first time (the chroot is kept and reused), then about 12 min.
#
#   sudo bash scripts/test_debian13.sh [CHROOT_DIR]     (default $TMPDIR/fenicsgran-debian13)
#
# The chroot gets this machine's extra CA certificates and pip.conf, so that `make test` can
# fetch the pinned ruff from PyPI behind the same proxy.  Uncommitted changes are not tested.
set -euo pipefail

cd "$(dirname "${BASH_SOURCE[0]}")/.."
ROOT=$(realpath -m "${1:-${TMPDIR:-/tmp}/fenicsgran-debian13}")
CLONE=srv/fenicsgran   # where the clone lives, relative to the chroot's root
MIRROR=${DEBIAN_MIRROR:-http://deb.debian.org/debian}

say() { echo "test_debian13: $*"; }
[[ $(id -u) -eq 0 ]] || { echo "test_debian13: error: run as root" >&2; exit 2; }

if [[ ! -x $ROOT/usr/bin/apt-get ]]; then
    command -v debootstrap >/dev/null || apt-get install -y -q debootstrap
    say "debootstrap trixie into $ROOT"
    debootstrap --variant=minbase trixie "$ROOT" "$MIRROR"
fi
echo "deb $MIRROR trixie main" > "$ROOT/etc/apt/sources.list"
cp /etc/resolv.conf "$ROOT/etc/resolv.conf"
# (a minbase chroot has no such directory until its ca-certificates package is installed)
mkdir -p "$ROOT/usr/local/share/ca-certificates"
cp /usr/local/share/ca-certificates/*.crt "$ROOT/usr/local/share/ca-certificates/" 2>/dev/null \
    || true
[[ -f /etc/pip.conf ]] && cp /etc/pip.conf "$ROOT/etc/pip.conf"

mounted=()
cleanup() { for m in "${mounted[@]}"; do umount -R "$m" 2>/dev/null || true; done; }
trap cleanup EXIT
for fs in proc sys dev; do
    if ! mountpoint -q "$ROOT/$fs"; then
        if [[ $fs == proc ]]; then mount -t proc proc "$ROOT/proc"
        else mount --rbind "/$fs" "$ROOT/$fs"; fi
        mounted+=("$ROOT/$fs")
    fi
done

say "cloning HEAD ($(git rev-parse --short HEAD)) into the chroot"
rm -rf "${ROOT:?}/$CLONE"
mkdir -p "$(dirname "$ROOT/$CLONE")"
git clone -q "$PWD" "$ROOT/$CLONE"
chroot "$ROOT" /usr/bin/env CLONE="$CLONE" /bin/bash -c '
    set -e
    export DEBIAN_FRONTEND=noninteractive
    apt-get update -qq
    apt-get install -y -q ca-certificates git make >/dev/null
    update-ca-certificates >/dev/null 2>&1 || true
    cd "/$CLONE"
    CI=true make test'
