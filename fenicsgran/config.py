"""Typed run configuration: dataclasses, TOML loading, ``--set`` overrides, validation.

A run configuration has the sections ``[mesh]``, ``[material]``, ``[loading]``,
``[solver]`` and ``[output]``.  The problem supplies the dataclasses of
``mesh`` and ``loading``, the constitutive model the one of ``material``;
``solver`` and ``output`` are common to all runs.

Every field carries its allowed range in its metadata (``bounds(lo, hi, ...)``).
Validation happens before any mesh is built and fails with
:class:`ConfigError`, a one-line message naming the key, the value and the
allowed range; the command line turns it into exit code 2.  Unknown keys are
errors, never silently ignored.
"""

from __future__ import annotations

import dataclasses
import os
import typing
from dataclasses import dataclass, field

try:  # Python >= 3.11
    import tomllib
except ModuleNotFoundError:  # pragma: no cover - Debian 12 ships 3.11
    import tomli as tomllib  # type: ignore

from fenicsgran.schema import (
    MAX_EXACT_INT,
    ConfigError,
    UnreadKeyError,
    bounds,
    check_fields,
    check_set_by_keys,
    check_variant_keys,
    require,
    short_repr,
)

__all__ = [
    "ConfigError",
    "bounds",
    "check_fields",
    "require",
    "SolverConfig",
    "OutputConfig",
    "RunConfig",
    "load_config",
    "has_config_key",
    "parse_value",
    "apply_override",
]


_ELASTIC_AMG = {"linear_solver": ("elastic_amg", "auto")}
"""``only_for`` of the keys of the elastic_amg path (``auto`` may choose it)."""

AUTO_ELASTIC_AMG_KEYS = ("auto_direct_max_dofs", "auto_direct_max_dofs_3d", "elastic_amg",
                         "jacobian_storage")
"""Solver keys that ``auto`` reads only when it may choose elastic_amg (not for a model whose
``Material.elastic_preconditioner`` is false)."""


@dataclass
class SolverConfig:
    """Nonlinear solver and step control.

    ``petsc_options`` are passed verbatim (without the leading dash) under the
    run's option prefix ``fenicsgran_``; command-line PETSc options given as
    ``--set solver.petsc_options.snes_monitor=`` land there too.
    """

    linear_solver: str = bounds(
        choices=("auto", "mumps", "gamg", "elastic_amg", "lagged_lu"),
        default="auto",
        doc="mumps: direct LU; gamg: GMRES + GAMG of the Jacobian; elastic_amg: FGMRES on the "
        "Jacobian preconditioned by an AMG of the elastic stiffness, set up once per run; "
        "lagged_lu: GMRES preconditioned by the LU of an earlier Jacobian, refactored when the "
        "Krylov iterations grow; "
        "auto: mumps up to auto_direct_max_dofs (auto_direct_max_dofs_3d in 3D), else elastic_amg "
        "(mumps at every size for a model whose tangent the elastic stiffness does not "
        "precondition: the Hencky cone)",
    )
    auto_direct_max_dofs: int = bounds(
        1,
        default=1_000_000,
        doc="auto's MUMPS limit on 1D/2D meshes (MUMPS is faster than elastic_amg per Newton "
        "iteration up to the largest size measured, 1.01M dofs: bench/README.md)",
        only_for={"linear_solver": ("auto",)},
    )
    auto_direct_max_dofs_3d: int = bounds(
        1,
        default=30_000,
        doc="auto's MUMPS limit on 3D meshes (MUMPS's cost per dof grows ×3.9 from 22k to 142k "
        "dofs; elastic_amg, with about twice the Newton iterations in softening, is the faster "
        "from about 30k: bench/README.md)",
        only_for={"linear_solver": ("auto",)},
    )
    elastic_amg: str = bounds(
        choices=("gamg", "hypre"),
        default="gamg",
        doc="the AMG of elastic_amg: PETSc GAMG (rigid-body near-nullspace) or hypre BoomerAMG",
        only_for=_ELASTIC_AMG,
    )
    jacobian_storage: str = bounds(
        choices=("auto", "assembled", "unassembled"),
        default="auto",
        doc="how elastic_amg stores the Jacobian: assembled (PETSc BAIJ/AIJ), or unassembled "
        "(PETSc MATIS: each rank keeps the sum over its own cells, inserted without messages; "
        "FGMRES only multiplies by it); auto: unassembled on more than one rank "
        "(bench/README.md, ninth series)",
        only_for=_ELASTIC_AMG,
    )
    snes_rtol: float = bounds(0.0, 1.0, lo_open=True, hi_open=True, default=1e-9)
    snes_atol: float = bounds(0.0, default=0.0, doc="absolute residual floor (N/m in plane strain)")
    snes_atol_relative: float = bounds(
        0.0,
        1.0,
        default=1e-9,
        doc="absolute tolerance as a fraction of the run's largest initial residual",
    )
    snes_max_it: int = bounds(1, 200, default=15)
    snes_stol: float = bounds(
        0.0,
        1.0,
        default=1e-11,
        doc="converged when the Newton update is below this fraction of |u| (roundoff floor)",
    )
    linesearch: str = bounds(choices=("basic", "bt", "l2", "cp"), default="cp")
    linesearch_max_it: int = bounds(
        1, 50, default=1, doc="line-search iterations per Newton step (cp: secant steps)"
    )
    dt_grow: float = bounds(1.0, 10.0, default=1.5, doc="step growth factor after easy steps")
    dt_cut: float = bounds(0.0, 1.0, lo_open=True, hi_open=True, default=0.5)
    easy_iterations: int = bounds(1, 100, default=5)
    min_dt_fraction: float = bounds(
        0.0, 1.0, lo_open=True, default=1e-3, doc="smallest step as a fraction of the nominal step"
    )
    max_dt_fraction: float = bounds(
        1.0, 100.0, default=1.0, doc="largest step as a multiple of the nominal step"
    )
    petsc_options: dict = field(default_factory=dict)

    def validate(self):
        """Require a solver that can use an unassembled Jacobian when one is asked for."""
        require(self.jacobian_storage != "unassembled"
                or self.linear_solver in ("auto", "elastic_amg"),
                f"solver.jacobian_storage = 'unassembled' needs solver.linear_solver = "
                f"'elastic_amg' (or 'auto'), not {self.linear_solver!r}: the other solvers "
                f"factor the Jacobian or build their AMG from it")


@dataclass
class OutputConfig:
    """``[output]``: what a run writes besides summary.json and history.csv."""

    xdmf_every: int = bounds(0, default=5, doc="write fields every N steps (0: only at the end)")
    plots: bool = True
    quiet: bool = False


@dataclass
class RunConfig:
    """A fully resolved configuration (what summary.json records)."""

    problem: str
    model: str
    mesh: typing.Any
    material: typing.Any
    loading: typing.Any
    solver: SolverConfig
    output: OutputConfig

    def as_dict(self) -> dict:
        """The resolved configuration as plain data (summary.json's ``config``)."""
        return {
            "problem": self.problem,
            "model": self.model,
            **{
                name: dataclasses.asdict(getattr(self, name))
                for name in ("mesh", "material", "loading", "solver", "output")
            },
        }


def parse_value(text: str):
    """Parse a ``--set`` value: TOML scalar syntax (numbers, booleans, strings, arrays)."""
    try:
        return tomllib.loads(f"v = {text}")["v"]
    except tomllib.TOMLDecodeError:
        return text  # bare word: a string


def apply_override(data: dict, assignment: str) -> None:
    """Apply ``section.key=value`` (nested keys allowed) to a raw config dict."""
    if "=" not in assignment:
        raise ConfigError(f"--set {assignment!r}: expected section.key=value")
    path, text = assignment.split("=", 1)
    keys = path.strip().split(".")
    if len(keys) < 2:
        raise ConfigError(f"--set {assignment!r}: expected section.key=value")
    node = data
    for k in keys[:-1]:
        node = node.setdefault(k, {})
        if not isinstance(node, dict):
            raise ConfigError(f"--set {assignment!r}: {k} is not a section")
    node[keys[-1]] = parse_value(text.strip())


def _build(section: str, cls, raw: dict, given=None):
    """The dataclass ``cls`` of a section from its raw values, checked (``given``: the keys the
    user set, checked against their variants; default all of ``raw``)."""
    if not isinstance(raw, dict):
        raise ConfigError(f"[{section}] must be a table, got {raw!r}")
    names = {f.name: f for f in dataclasses.fields(cls)}
    for key in raw:
        if key not in names:
            allowed = ", ".join(sorted(names))
            raise ConfigError(f"unknown config key {section}.{key} (allowed: {allowed})")
    kwargs = {}
    for key, value in raw.items():
        default = names[key].default
        if isinstance(value, int) and not isinstance(value, bool) and abs(value) > MAX_EXACT_INT:
            raise ConfigError(f"{section}.{key} = {short_repr(value)} is not a usable number")
        if isinstance(default, float) and isinstance(value, int) and not isinstance(value, bool):
            value = float(value)
        numeric = isinstance(default, (int, float)) and not isinstance(default, bool)
        if numeric and (isinstance(value, bool) or not isinstance(value, (int, float))):
            raise ConfigError(f"{section}.{key} = {value!r} must be a number")
        if isinstance(default, int) and not isinstance(default, bool) and isinstance(value, float):
            if not value.is_integer():
                raise ConfigError(f"{section}.{key} = {value!r} must be an integer")
            value = int(value)
        if isinstance(default, bool) and not isinstance(value, bool):
            raise ConfigError(f"{section}.{key} = {value!r} must be true or false")
        if isinstance(default, str) and not isinstance(value, str):
            raise ConfigError(f"{section}.{key} = {value!r} must be a string")
        kwargs[key] = value
    obj = cls(**kwargs)
    check_fields(section, obj)
    check_variant_keys(section, obj, raw if given is None else given)
    check_set_by_keys(section, obj, raw if given is None else given)
    if hasattr(obj, "validate"):
        obj.validate()
    return obj


def read_toml(file) -> dict:
    """The table of a TOML config file; ConfigError (one line) when it cannot be one."""
    name = repr(str(file))
    if os.path.isdir(file):
        raise ConfigError(f"config file {name} is a directory, not a TOML file")
    if not os.path.isfile(file):
        raise ConfigError(f"config file {name} does not exist")
    try:
        with open(file, "rb") as fh:
            raw = fh.read()
    except OSError as e:
        raise ConfigError(f"config file {name} cannot be read: {e.strerror}") from None
    try:
        text = raw.decode("utf-8")
    except UnicodeDecodeError as e:
        raise ConfigError(
            f"config file {name} is not UTF-8 text (byte {e.start}): a TOML file is expected"
        ) from None
    if "\x00" in text:
        raise ConfigError(f"config file {name} is a binary file, not TOML")
    try:
        return tomllib.loads(text)
    except tomllib.TOMLDecodeError as e:
        raise ConfigError(f"config file {name}: {e}") from None


def min_stiffness_degree(displacement_degree: int) -> int:
    """The quadrature degree that integrates the stiffness of degree-p displacements exactly.

    The small strain of P_p is of degree p − 1, the elastic stiffness integrand ε(u):C:ε(v)
    of degree 2(p − 1) (affine cells; at least 1).
    """
    return max(1, 2 * (displacement_degree - 1))


def check_stiffness_quadrature(degree: int, quadrature_degree: int) -> None:
    """Refuse, before any mesh is built, a ``mesh.quadrature_degree`` of the solid driver below
    :func:`min_stiffness_degree` of ``mesh.degree`` (:class:`ConfigError`).  Only a degree the
    user gave can be refused: when none is given, :func:`load_config` raises the schema's
    default to :func:`min_stiffness_degree` (``mesh.degree = 3`` alone runs with degree 4).

    Such a rule does not integrate the stiffness exactly and can leave zero-energy modes (P2
    with one point per cell).  The rules with a weight <= 0, which depend on the cell, are
    refused once the mesh is there (:class:`fenicsgran.quadrature.QuadratureData`).
    """
    need = min_stiffness_degree(degree)
    if quadrature_degree < need:
        raise ConfigError(
            f"mesh.quadrature_degree = {quadrature_degree}: the quadrature rule is below {need}, "
            f"the degree of the elastic stiffness's integrand for mesh.degree = {degree}: it "
            f"does not integrate the stiffness exactly and can leave zero-energy modes "
            f"(hourglassing); use {need} or more")


def _section_classes(spec, model_name: str) -> dict:
    """The dataclass of each configuration section of a problem (``spec``) with a model."""
    from fenicsgran.registry import MODELS

    return {"mesh": spec.mesh_config, "loading": spec.loading_config,
            "material": MODELS[model_name].config, "solver": SolverConfig,
            "output": OutputConfig}


def has_config_key(problem: str, model: str | None, assignment: str) -> bool:
    """Whether the key of ``section.key=value`` (or of ``section.key``) is one of ``problem``'s
    configuration with ``model`` (None: the problem's default model), whatever its value.

    A demo that hands the same ``--set`` to two problems (e.g. ``hopper_flow`` and the Lagrangian
    ``hopper``) leaves out of a run only the keys that run does not know; the values are checked
    together by :func:`load_config`, since one may bound another (``alpha0 >= alpha_star``).
    Keys below ``solver.petsc_options`` are PETSc's and always allowed.
    """
    from fenicsgran.registry import PROBLEMS

    spec = PROBLEMS[problem]
    keys = assignment.split("=", 1)[0].strip().split(".")
    if len(keys) < 2:
        return False
    section, key = keys[0], keys[1]
    classes = _section_classes(spec, model or spec.default_model)
    if section not in classes:
        return False
    if section == "solver" and key == "petsc_options":
        return True
    return key in {f.name for f in dataclasses.fields(classes[section])}


PETSC_TWINS = {
    "snes_linesearch_type": "linesearch",
    "snes_linesearch_max_it": "linesearch_max_it",
    "snes_rtol": "snes_rtol",
    "snes_atol": "snes_atol",
    "snes_stol": "snes_stol",
    "snes_max_it": "snes_max_it",
}
"""PETSc options that the checked ``[solver]`` keys set (option -> key).  Given again under
``solver.petsc_options`` (or as ``-fenicsgran_<option>`` on the command line) they would
override the key unchecked, while summary.json recorded the key's value."""


def refuse_petsc_twins(names, where: str) -> None:
    """ConfigError for a PETSc option name (without dashes or prefix) that a checked
    ``[solver]`` key sets (:data:`PETSC_TWINS`)."""
    for name in names:
        if name in PETSC_TWINS:
            key = f"solver.{PETSC_TWINS[name]}"
            if where.endswith("picard_") and name == "snes_max_it":
                key = "loading.picard_iterations"   # the Picard solve's own limit
            raise ConfigError(f"{where}{name} would override {key} without its check: "
                              f"set {key} instead")


FLOW_IGNORED_KEYS = {
    "solver": ("linear_solver", "auto_direct_max_dofs", "auto_direct_max_dofs_3d", "elastic_amg",
               "jacobian_storage", "dt_grow", "dt_cut", "min_dt_fraction", "max_dt_fraction"),
    "output": ("xdmf_every",),
}
"""Keys of the solid driver that the flow driver (:mod:`fenicsgran.flow`) does not read: it
solves every Newton system with MUMPS, continues in δ and η instead of stepping in time, and
writes its fields once, at the end."""


def _refuse_keys_the_flow_driver_ignores(problem: str, solver_given: dict, output_given: dict):
    """ConfigError for a given key the flow driver would silently ignore."""
    for section, given in (("solver", solver_given), ("output", output_given)):
        for key in FLOW_IGNORED_KEYS[section]:
            if key in given:
                raise UnreadKeyError(
                    f"{section}.{key} = {given[key]!r} is not used by {problem}, whose steady "
                    f"flow driver solves with MUMPS, continues in the regularization instead of "
                    f"stepping in time and writes its fields once at the end: remove the key",
                    f"{section}.{key}")


def load_config(
    problem: str,
    *,
    file: str | os.PathLike | None = None,
    model: str | None = None,
    overrides: typing.Sequence[str] = (),
) -> RunConfig:
    """Resolve a run configuration: defaults < TOML file < ``--model`` < ``--set``.

    Raises ConfigError (one line) on any unknown key or bad value.
    """
    from fenicsgran.registry import (
        MODELS,
        PROBLEMS,
    )  # the registries import the problems, not config

    if problem not in PROBLEMS:
        raise ConfigError(f"unknown problem {problem!r} (available: {', '.join(sorted(PROBLEMS))})")
    spec = PROBLEMS[problem]
    data = read_toml(file) if file is not None else {}
    for assignment in overrides:
        apply_override(data, assignment)
    allowed_top = {"problem", "model", "mesh", "material", "loading", "solver", "output"}
    for key in data:
        if key not in allowed_top:
            raise ConfigError(
                f"unknown config key {key!r} (allowed: {', '.join(sorted(allowed_top))})"
            )
    if "problem" in data and data["problem"] != problem:
        raise ConfigError(
            f"problem = {data['problem']!r} in the config file, but {problem!r} was asked for"
        )
    for section in ("mesh", "material", "loading", "solver", "output"):
        if section in data and not isinstance(data[section], dict):
            raise ConfigError(
                f"[{section}] must be a table of keys, got {type(data[section]).__name__} "
                f"{data[section]!r}"
            )
    model_name = model if model is not None else data.get("model", spec.default_model)
    if not isinstance(model_name, str):
        raise ConfigError(f"model must be a name (one of {sorted(MODELS)}), got {model_name!r}")
    if model_name not in MODELS:
        raise ConfigError(f"model = {model_name!r} is not one of {sorted(MODELS)}")
    if model_name not in spec.models:
        raise ConfigError(
            f"model = {model_name!r} is not available for {problem} "
            f"(available: {list(spec.models)})"
        )
    solver_raw = dict(data.get("solver", {}))
    petsc = solver_raw.pop("petsc_options", {})
    if not isinstance(petsc, dict):
        raise ConfigError("solver.petsc_options must be a table of PETSc options")
    for name, value in petsc.items():
        if isinstance(value, (dict, list)):
            raise ConfigError(f"solver.petsc_options.{name} = {value!r}: a PETSc option takes "
                              f"one value (a number, a word or true), not a table or a list")
    refuse_petsc_twins([str(k).lstrip("-") for k in petsc], "solver.petsc_options.")
    classes = _section_classes(spec, model_name)
    if spec.driver == "flow":   # before the solver's own checks, whose advice would not apply
        _refuse_keys_the_flow_driver_ignores(problem, solver_raw, data.get("output", {}))
    solver = _build("solver", classes["solver"], {**spec.solver_defaults, **solver_raw},
                    given=set(solver_raw))
    solver.petsc_options = {str(k): ("" if v is True else str(v)) for k, v in petsc.items()}
    material_defaults = spec.material_defaults.get(model_name, {})
    material_raw = {**material_defaults, **data.get("material", {})}
    mesh = _build("mesh", classes["mesh"], data.get("mesh", {}))
    loading = _build("loading", classes["loading"], data.get("loading", {}))
    if spec.check_sections is not None:
        spec.check_sections(mesh, loading)
    if spec.driver == "solid":
        if "quadrature_degree" not in data.get("mesh", {}):
            # the schema's default follows the displacement degree (P3: 4), a given value is checked
            mesh.quadrature_degree = max(mesh.quadrature_degree, min_stiffness_degree(mesh.degree))
        check_stiffness_quadrature(mesh.degree, mesh.quadrature_degree)
    material = _build("material", classes["material"], material_raw,
                      given=set(data.get("material", {})))
    model_obj = MODELS[model_name](material)   # (numbers only: no mesh, no forms)
    if spec.driver == "flow":
        unread = sorted(set(data.get("material", {})) - material.flowing_limit_keys())
        if unread:
            raise UnreadKeyError(
                f"material.{unread[0]} is not used by {problem}, which runs the flowing "
                f"(critical-state) limit of {model_name} (it reads "
                f"{', '.join(sorted(material.flowing_limit_keys()))}): remove the key",
                f"material.{unread[0]}")
        model_obj.flowing_limit()   # its own checks (ψ = 0), before the mesh
    if (spec.driver == "solid" and solver.linear_solver == "auto"
            and not model_obj.elastic_preconditioner):
        for key in AUTO_ELASTIC_AMG_KEYS:
            if key in solver_raw:
                raise UnreadKeyError(
                    f"solver.{key} is not used with {model_name}: linear_solver = 'auto' gives "
                    f"this model MUMPS at every size (the elastic stiffness does not precondition "
                    f"its tangent on the cone): remove the key or choose solver.linear_solver",
                    f"solver.{key}")
    if "bulk_density" in data.get("loading", {}) and model_obj.reference_density is not None:
        raise UnreadKeyError(
            f"loading.bulk_density is not used with {model_name}, whose own density "
            f"(material.rho0, and rho_star in flow) the run takes: remove the key",
            "loading.bulk_density")
    return RunConfig(
        problem=problem,
        model=model_name,
        mesh=mesh,
        material=material,
        loading=loading,
        solver=solver,
        output=_build("output", classes["output"], data.get("output", {})),
    )
