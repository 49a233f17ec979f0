"""Command line: ``fenicsgran list`` and ``fenicsgran run PROBLEM ...``.

::

    fenicsgran list
    fenicsgran calibrate --mu 0.3 --nu 0.2 [--pressure 1e5] [--toml calibrated.toml]
    fenicsgran run PROBLEM [-c file.toml] [--model NAME] [--set sec.key=value ...] [-o OUTDIR]
                   [--quiet] [PETSc options, e.g. -fenicsgran_snes_monitor]
    mpirun -n 2 fenicsgran run biaxial -o results/biaxial

A bad configuration is reported as one line naming the key, the value and the
allowed range, with exit code 2, before any mesh is built or file written.
"""

from __future__ import annotations

import argparse
import dataclasses
import logging
import re
import sys

from fenicsgran.logs import setup_logging


def _parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="fenicsgran", description=__doc__.split("\n")[0])
    sub = p.add_subparsers(dest="command", required=True)
    sub.add_parser("list", help="problems, models and their default configuration")
    r = sub.add_parser("run", help="run a problem")
    r.add_argument("problem")
    r.add_argument("-c", "--config", help="TOML configuration file")
    r.add_argument("--model", help="constitutive model (default: the problem's)")
    r.add_argument(
        "--set",
        dest="overrides",
        action="append",
        default=[],
        metavar="SEC.KEY=VALUE",
        help="override one config value (repeatable)",
    )
    r.add_argument("-o", "--outdir", help="output directory (default results/PROBLEM)")
    r.add_argument("-q", "--quiet", action="store_true", help="warnings and errors only")
    r.add_argument(
        "--overwrite",
        action="store_true",
        help="replace the results of another run found in the output directory",
    )
    c = sub.add_parser(
        "calibrate",
        help="Nikolaevskii parameters from grain properties "
        "(random packing of frictional Hertz–Mindlin spheres)",
    )
    c.add_argument("--mu", type=float, required=True, help="interparticle friction coefficient μ")
    c.add_argument("--nu", type=float, required=True, help="grain Poisson ratio ν")
    c.add_argument("--shear-modulus", type=float, default=29.0e9, help="grain shear modulus, Pa")
    c.add_argument("--pressure", type=float, default=100.0e3, help="calibration pressure p, Pa")
    c.add_argument("--alpha0-rule", choices=("matching", "first_slip"), default="matching",
                   help="initial friction α0: 'matching' (the micromechanical dilatancy meets "
                   "(4.3)), or 'first_slip' (α0 = 2ξ/√3, which the hardening variant accepts "
                   "only when it is ≥ α* = sin 2 arctan μ: rough grains, μ ≳ 0.65)")
    c.add_argument("--ep-star", type=float, default=None, help="override the plastic dilation e_p*")
    c.add_argument("--toml", help="also write the [material] table to this TOML file")
    return p


def _calibrate(args) -> int:
    from fenicsgran.micromechanics import calibrate_nikolaevskii, format_calibration

    try:
        result = calibrate_nikolaevskii(
            args.mu,
            args.nu,
            shear_modulus_grain=args.shear_modulus,
            confining_pressure=args.pressure,
            alpha0_rule=args.alpha0_rule,
            ep_star=args.ep_star,
        )
    except ValueError as e:
        print(f"fenicsgran: calibrate: {e}", file=sys.stderr)
        return 2
    print(format_calibration(result))
    if args.toml:
        try:
            with open(args.toml, "w") as fh:
                fh.write('model = "nikolaevskii"\n\n[material]\n')
                for k, v in result["material"].items():
                    fh.write(f"{k} = {v!r}\n" if not isinstance(v, str) else f'{k} = "{v}"\n')
        except OSError as e:
            print(f"fenicsgran: calibrate: cannot write --toml {args.toml}: {e.strerror}",
                  file=sys.stderr)
            return 2
    return 0


def _list() -> int:
    from fenicsgran.config import load_config
    from fenicsgran.registry import MODELS, PROBLEMS

    print("problems:")
    for name, spec in PROBLEMS.items():
        print(f"  {name:14s} {spec.description}  (models: {', '.join(spec.models)})")
    print("models:")
    for name, cls in MODELS.items():
        print(f"  {name:14s} {(cls.__doc__ or '').strip().splitlines()[0]}")
    for name in PROBLEMS:
        cfg = load_config(name)
        print(f"\ndefault configuration of {name}:")
        for section, values in cfg.as_dict().items():
            if isinstance(values, dict):
                print(f"  [{section}]")
                for k, v in values.items():
                    print(f"    {k} = {v!r}")
            else:
                print(f"  {section} = {values!r}")
    return 0


_NEGATIVE_NUMBER = re.compile(r"^-(\d|\.\d|inf\b)", re.IGNORECASE)


def _is_option_value(token: str) -> bool:
    """Whether the token after a PETSc option is its value: not an option itself, except a
    negative number (``-fenicsgran_snes_divergence_tolerance -1``)."""
    return not token.startswith("-") or bool(_NEGATIVE_NUMBER.match(token))


def _set_petsc_options(args) -> None:
    """Put ``-name [value]`` pairs into PETSc's options database."""
    from petsc4py import PETSc

    opts = PETSc.Options()
    i = 0
    while i < len(args):
        name = args[i].lstrip("-")
        if i + 1 < len(args) and _is_option_value(args[i + 1]):
            opts[name] = args[i + 1]
            i += 2
        else:
            opts[name] = ""
            i += 1


PETSC_GLOBAL_OPTIONS = frozenset(
    {
        "-options_left",
        "-options_file",
        "-options_monitor",
        "-on_error_abort",
        "-on_error_attach_debugger",
        "-objects_dump",
        "-checkstack",
        "-check_pointer_intensity",
        "-citations",
        "-info",
        "-log_view",
        "-log_summary",
        "-malloc_debug",
        "-malloc_dump",
        "-memory_view",
        "-help",
    }
)
"""PETSc options without an underscore or starting like our short options (-c, -o) that are
still PETSc's (every other single-dash option with an underscore is PETSc's too)."""

OUR_SHORT_OPTIONS = ("-c", "-o", "-q", "-h")
_PETSC_NAME = re.compile(r"-[a-z][a-z0-9_]*\Z")


def _prefixed_petsc_names(petsc_args) -> list:
    """(prefix, option name) of the run's solvers' options (``-fenicsgran_…``,
    ``-fenicsgran_picard_…``) in the command line's PETSc arguments, without dashes."""
    names = []
    for a in petsc_args:
        name = a.split("=", 1)[0].lstrip("-")
        for prefix in ("fenicsgran_picard_", "fenicsgran_"):
            if a.startswith("-") and name.startswith(prefix):
                names.append((prefix, name[len(prefix):]))
                break
    return names


def split_petsc_options(argv: list) -> tuple:
    """(PETSc arguments, our arguments): ``-name_with_underscore [value]`` and the known PETSc
    globals go to PETSc; argparse keeps its own forms, also attached ones (``-oresults/x_y``,
    ``-cmy_cfg.toml``), and the ``--long`` options.  A token that starts like one of our short
    options but is spelt as a PETSc option name (lower case, digits and underscores only, e.g.
    ``-options_view``, ``-help_intro``) is PETSc's; an attached path is ours when it has a
    ``/`` or a ``.`` in it."""
    petsc_args, ours = [], []
    i = 0
    while i < len(argv):
        a = argv[i]
        name = a.split("=", 1)[0]
        petsc = (
            a.startswith("-")
            and not a.startswith("--")
            and len(a) > 2
            and (
                name in PETSC_GLOBAL_OPTIONS
                or ("_" in a and (not a.startswith(OUR_SHORT_OPTIONS) or _PETSC_NAME.match(name)))
            )
        )
        if petsc:
            petsc_args.append(a)
            if i + 1 < len(argv) and _is_option_value(argv[i + 1]):
                petsc_args.append(argv[i + 1])
                i += 1
        else:
            ours.append(a)
        i += 1
    return petsc_args, ours


def _print_results(summary: dict, outdir: str) -> None:
    log = logging.getLogger("fenicsgran")
    log.info(
        "done in %.1f s: %d steps, %d Newton iterations, converged=%s (%s); results in %s",
        summary["wall_time_s"],
        summary["steps"],
        summary["newton_iterations"],
        summary["converged"],
        summary["stop_reason"],
        outdir,
    )
    for k, v in summary["results"].items():
        if not isinstance(v, (dict, list)):
            log.info("  %s = %s", k, v)
        elif isinstance(v, dict) and not any(isinstance(vv, (list, dict)) for vv in v.values()):
            log.info(
                "  %s = %s",
                k,
                {
                    kk: (float(round(vv, 4)) if isinstance(vv, float) else vv)
                    for kk, vv in v.items()
                },
            )


def _abort_all_ranks(comm, exc: BaseException) -> None:
    """One message for an exception on this rank, then MPI_Abort: no rank is left waiting."""
    import traceback

    traceback.print_exception(type(exc), exc, exc.__traceback__, file=sys.stderr)
    print(
        f"fenicsgran: error on rank {comm.rank} of {comm.size}: {type(exc).__name__}: {exc}; "
        "aborting all ranks",
        file=sys.stderr,
        flush=True,
    )
    comm.Abort(1)


def _run(args, petsc_args) -> int:
    from mpi4py import MPI

    comm = MPI.COMM_WORLD
    from fenicsgran import interrupt
    from fenicsgran.config import ConfigError, load_config, refuse_petsc_twins
    from fenicsgran.output import OutputDirError, prepare_outdir

    outdir = f"results/{args.problem}" if args.outdir is None else args.outdir
    try:
        if not outdir.strip():
            raise OutputDirError(f"-o {outdir!r}: the output directory needs a name")
        cfg = load_config(
            args.problem, file=args.config, model=args.model, overrides=args.overrides
        )
        for prefix, name in _prefixed_petsc_names(petsc_args):
            refuse_petsc_twins([name], f"-{prefix}")
        prepare_outdir(outdir, comm, overwrite=args.overwrite)
    except (ConfigError, OutputDirError) as e:
        if comm.rank == 0:
            kind = "config error" if isinstance(e, ConfigError) else "error"
            print(f"fenicsgran: {kind}: {e}", file=sys.stderr)
        return 2
    if args.quiet:
        cfg.output = dataclasses.replace(cfg.output, quiet=True)
    setup_logging(cfg.output.quiet, comm.rank)
    _set_petsc_options(petsc_args)
    from fenicsgran.run import execute

    interrupt.install()
    try:
        summary = execute(cfg, outdir, comm)
    except (
        ConfigError
    ) as e:  # found once the mesh exists (a mesh file's groups or extent): collective
        if comm.rank == 0:
            print(f"fenicsgran: config error: {e}", file=sys.stderr)
        return 2
    except BaseException as e:
        if comm.size > 1:
            _abort_all_ranks(comm, e)
        raise
    finally:
        interrupt.uninstall()
    if comm.rank == 0:
        if summary.get("unused_petsc_options"):
            logging.getLogger("fenicsgran").warning(
                "PETSc options set but never used: %s (a typo? options of the solver need "
                "the prefix -fenicsgran_, e.g. -fenicsgran_snes_monitor)",
                " ".join(summary["unused_petsc_options"]),
            )
        if not cfg.output.quiet:
            _print_results(summary, outdir)
    if summary.get("signal"):
        return 128 + summary["signal"]
    return 0 if summary["converged"] else 1


def main(argv=None) -> int:
    """The ``fenicsgran`` command; returns the exit code (0 done, 1 not converged, 2 bad input,
    128 + N interrupted by signal N)."""
    argv = list(sys.argv[1:] if argv is None else argv)
    petsc_args, ours = split_petsc_options(argv)
    args = _parser().parse_args(ours)
    if args.command == "list":
        return _list()
    if args.command == "calibrate":
        return _calibrate(args)
    return _run(args, petsc_args)


if __name__ == "__main__":
    sys.exit(main())
