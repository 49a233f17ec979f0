"""Fixtures shared by the whole fenicsgran test suite.

Command-line and MPI tests run the program in a subprocess, as
``python -m mpi4py -m fenicsgran ARGS`` — under ``mpirun -n N`` when N > 1.
Running through ``-m mpi4py`` matters: an uncaught exception on any rank then
calls ``MPI_Abort`` and takes all ranks down, instead of leaving the other
ranks blocked in a collective call forever.  Every run also has a timeout
(after which the whole process group is killed), so a deadlock fails the test
rather than hanging CI.

The mpirun command comes from the environment variable ``FENICSGRAN_MPIRUN``
(the Makefile exports it, e.g. ``"mpirun --allow-run-as-root --oversubscribe"``,
without ``-n``); otherwise ``mpirun``/``mpiexec`` is looked up on PATH, with
``--allow-run-as-root`` added when running as root and ``--oversubscribe``
for Open MPI.  Tests that need mpirun are skipped, with the reason, if none is
found.

Fixtures: ``mpirun_cmd``, ``python_exe``, ``run_cli``, ``tmp_outdir``.
"""

from __future__ import annotations

import os
import shlex
import shutil
import signal
import subprocess
import sys
from pathlib import Path
from typing import Callable, Mapping, Optional, Sequence

import pytest

REPO_ROOT = Path(__file__).resolve().parent.parent


# --------------------------------------------------------------------------- JIT
def _patient_jit_under_xdist() -> None:
    """Under pytest-xdist, let a worker wait for the other worker's form compilation.

    ffcx compiles a form once per cache; a second process that needs the same form meanwhile
    waits for it, but only ``timeout`` seconds (dolfinx's default 10 s, shorter than the
    compilation of the 3D Hencky forms), and then fails.  The workers and the runs they start
    read ``$XDG_CONFIG_HOME/dolfinx/dolfinx_jit_parameters.json``; this points them to one
    with a 10 min timeout.  Set before dolfinx is imported (it reads the file once).
    """
    if "PYTEST_XDIST_WORKER" not in os.environ or "FENICSGRAN_TEST_JIT_CONFIG" in os.environ:
        return
    import json
    import tempfile

    home = Path(tempfile.gettempdir()) / f"fenicsgran-test-config-{os.getuid()}"
    (home / "dolfinx").mkdir(parents=True, exist_ok=True)
    target = home / "dolfinx" / "dolfinx_jit_parameters.json"
    part = target.with_suffix(f".{os.getpid()}.tmp")
    part.write_text(json.dumps({"timeout": 600}))
    os.replace(part, target)
    os.environ["XDG_CONFIG_HOME"] = str(home)
    os.environ["FENICSGRAN_TEST_JIT_CONFIG"] = str(target)


_patient_jit_under_xdist()


# --------------------------------------------------------------------------- mpirun
def _is_open_mpi(exe: str) -> bool:
    try:
        out = subprocess.run([exe, "--version"], capture_output=True, text=True, timeout=30)
    except (OSError, subprocess.SubprocessError):
        return False
    text = out.stdout + out.stderr
    return "Open MPI" in text or "OpenRTE" in text


def _find_mpirun() -> tuple[Optional[list[str]], str]:
    """Return (command-prefix ending in "-n", "") or (None, reason-for-skip)."""
    env = os.environ.get("FENICSGRAN_MPIRUN", "").strip()
    if env:
        cmd = shlex.split(env)
        if shutil.which(cmd[0]) is None:
            return None, f"FENICSGRAN_MPIRUN={env!r}: {cmd[0]!r} not found on PATH"
    else:
        exe = shutil.which("mpirun") or shutil.which("mpiexec")
        if exe is None:
            return None, (
                "mpirun/mpiexec not found on PATH (install openmpi-bin, or set FENICSGRAN_MPIRUN)"
            )
        cmd = [exe]
        if _is_open_mpi(exe):
            if hasattr(os, "geteuid") and os.geteuid() == 0:
                cmd.append("--allow-run-as-root")
            cmd.append("--oversubscribe")
    if cmd[-1] not in ("-n", "-np"):
        cmd.append("-n")
    return cmd, ""


_MPIRUN_CACHE: Optional[tuple[Optional[list[str]], str]] = None


def _mpirun_or_skip() -> list[str]:
    global _MPIRUN_CACHE
    if _MPIRUN_CACHE is None:
        _MPIRUN_CACHE = _find_mpirun()
    cmd, reason = _MPIRUN_CACHE
    if cmd is None:
        pytest.skip(reason)
    return list(cmd)


@pytest.fixture(scope="session")
def mpirun_cmd() -> list[str]:
    """mpirun command prefix ending in ``-n``; append the rank count.

    e.g. ``["mpirun", "--allow-run-as-root", "--oversubscribe", "-n"]``.
    Skips the test if no mpirun is available.
    """
    return _mpirun_or_skip()


# --------------------------------------------------------------------------- python
@pytest.fixture(scope="session")
def python_exe() -> str:
    """The interpreter running the tests (the .venv python under ``make test``)."""
    return sys.executable


# --------------------------------------------------------------------------- run_cli
def _tail(text: Optional[str], n: int = 60) -> str:
    if not text:
        return "<empty>"
    lines = text.splitlines()
    return "\n".join(lines[-n:])


def _run(
    cmd: Sequence[str],
    env: Mapping[str, str],
    timeout: float,
    cwd,
) -> subprocess.CompletedProcess:
    """subprocess.run with a timeout that kills the whole process group.

    mpirun is started in its own session; on timeout it gets SIGTERM (Open MPI
    forwards it to the ranks), then SIGKILL for the whole group, and the test
    fails with the tail of the captured output.
    """
    proc = subprocess.Popen(
        list(cmd),
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        stdin=subprocess.DEVNULL,
        text=True,
        env=dict(env),
        cwd=cwd,
        start_new_session=True,
    )
    timed_out = False
    try:
        out, err = proc.communicate(timeout=timeout)
    except subprocess.TimeoutExpired:
        timed_out = True
        for sig, grace in ((signal.SIGTERM, 10), (signal.SIGKILL, 10)):
            try:
                os.killpg(proc.pid, sig)
            except ProcessLookupError:
                pass
            try:
                out, err = proc.communicate(timeout=grace)
                break
            except subprocess.TimeoutExpired:
                continue
        else:  # pragma: no cover - pipes still held open by a stray process
            proc.kill()
            out, err = "", ""
    except BaseException:  # e.g. KeyboardInterrupt: leave no ranks behind
        try:
            os.killpg(proc.pid, signal.SIGKILL)
        except ProcessLookupError:
            pass
        proc.wait()
        raise
    if timed_out:
        pytest.fail(
            f"timed out after {timeout:g} s: {shlex.join(cmd)}\n"
            f"--- stdout (tail) ---\n{_tail(out)}\n--- stderr (tail) ---\n{_tail(err)}",
            pytrace=False,
        )
    return subprocess.CompletedProcess(list(cmd), proc.returncode, out, err)


RunCli = Callable[..., subprocess.CompletedProcess]


@pytest.fixture
def run_cli() -> RunCli:
    """Helper running the fenicsgran command line in a subprocess.

    ``run_cli(args, nprocs=1, timeout=900, cwd=None, env=None)`` runs
    ``[sys.executable, "-m", "mpi4py", "-m", "fenicsgran", *args]``, prefixed by
    ``mpirun ... -n nprocs`` when ``nprocs > 1`` (skipping the test if there is
    no mpirun), with ``OMP_NUM_THREADS=1`` and captured text output, and
    returns the ``subprocess.CompletedProcess`` (check ``returncode`` yourself;
    ``stdout``/``stderr`` are strings).  ``env`` adds/overrides environment
    variables.  A run exceeding ``timeout`` seconds is killed and fails the test.
    ``run_cli.problem(name, outdir, *overrides, model=None, nprocs=1)`` runs one
    problem and returns its ``summary.json`` (asserting a zero exit code).
    """

    def run(
        args: Sequence[str],
        nprocs: int = 1,
        timeout: float = 900,
        cwd=None,
        env: Optional[Mapping[str, str]] = None,
    ) -> subprocess.CompletedProcess:
        cmd = [sys.executable, "-m", "mpi4py", "-m", "fenicsgran", *map(str, args)]
        if nprocs > 1:
            cmd = [*_mpirun_or_skip(), str(nprocs), *cmd]
        full_env = dict(os.environ)
        full_env["OMP_NUM_THREADS"] = "1"
        full_env.setdefault("OMPI_MCA_btl_vader_single_copy_mechanism", "none")
        if env:
            full_env.update(env)
        return _run(cmd, full_env, timeout, cwd)

    def problem(name, outdir, *overrides, model=None, nprocs=1):
        """``fenicsgran run NAME -o OUTDIR --quiet [--model M] --set ...``; asserts exit 0 and
        returns the parsed ``summary.json``."""
        import json

        args = ["run", name, "-o", str(outdir), "--quiet"] + (["--model", model] if model else [])
        for o in overrides:
            args += ["--set", o]
        proc = run(args, nprocs=nprocs)
        assert proc.returncode == 0, proc.stdout[-3000:] + proc.stderr[-3000:]
        return json.loads((Path(outdir) / "summary.json").read_text())

    run.problem = problem
    return run


# --------------------------------------------------------------------------- tmp dir
@pytest.fixture(scope="session")
def band_3d_config() -> Path:
    """``demos/cylinder_band_3d.toml``: the 3D cylinder's planar-band case (contracting cone,
    docs/cylinder_localization.md, "Sixth series", run v5; 124k dofs, about 4 min on 2 ranks),
    also run by ``demos/cylinder_compression.py --3d``."""
    return Path(__file__).resolve().parents[1] / "demos" / "cylinder_band_3d.toml"


@pytest.fixture
def tmp_outdir(tmp_path: Path) -> Path:
    """A fresh, empty output directory for one test (under pytest's tmp_path)."""
    out = tmp_path / "out"
    out.mkdir()
    return out


# --------------------------------------------------------------------------- markers
def pytest_collection_modifyitems(config, items):
    """A test that uses the ``mpirun_cmd`` fixture starts mpirun: mark it ``mpi`` (scripts/test.sh
    runs those one at a time, after the single-process tests).

    The collection order stays as it is (unit before verification).  Long runs first made the
    suite slower: pytest-xdist 3.1 hands the first quarter of the tests out to the workers
    round robin, so one worker got more of the long runs and the other waited (serial phase
    17:55 against 9:36 with the default order, both from a clean clone on an idle machine)."""
    for item in items:
        if "mpirun_cmd" in getattr(item, "fixturenames", ()):
            item.add_marker(pytest.mark.mpi)
