"""Registries: constitutive models, problems and drivers by name, and the factories that build them.

Nothing imports this module at package import time; :func:`fenicsgran.config.load_config`,
the command line and :func:`fenicsgran.run.execute` do, when they need the names.
"""

from __future__ import annotations

from fenicsgran.materials.hencky_cone import HenckyCone
from fenicsgran.materials.nikolaevskii import NikolaevskiiPerzyna
from fenicsgran.problems import (
    biaxial,
    couette,
    cylinder,
    hopper,
    hopper_flow,
    inclined_plane,
    shear_layer,
)

MODELS = {cls.name: cls for cls in (NikolaevskiiPerzyna, HenckyCone)}
"""Model name -> :class:`~fenicsgran.materials.base.Material` subclass."""

PROBLEMS = {
    s.name: s
    for s in (
        biaxial.SPEC,
        inclined_plane.SPEC,
        cylinder.SPEC,
        shear_layer.SPEC,
        couette.SPEC,
        hopper.SPEC,
        hopper_flow.SPEC,
    )
}
"""Problem name -> :class:`~fenicsgran.problems.spec.ProblemSpec`."""


def build_material(cfg):
    """The model of a resolved run configuration, built from its ``[material]`` section."""
    return MODELS[cfg.model](cfg.material)


def build_problem(cfg, comm, material=None):
    """The problem of a resolved run configuration (mesh built, collective), with its material."""
    return PROBLEMS[cfg.problem].problem(
        cfg, comm, material if material is not None else build_material(cfg)
    )


def driver_class(cfg):
    """The driver class that runs ``cfg.problem`` (its ProblemSpec's ``driver``)."""
    driver = PROBLEMS[cfg.problem].driver
    if driver == "solid":
        from fenicsgran.simulation import Simulation

        return Simulation
    if driver == "flow":
        from fenicsgran.flow import SteadyFlow

        return SteadyFlow
    raise KeyError(f"unknown driver {driver!r} of problem {cfg.problem!r}")


def register_model(cls) -> None:
    """Add a model class (a :class:`~fenicsgran.materials.base.Material`) under ``cls.name``."""
    from fenicsgran.materials.base import Material

    if not (isinstance(cls, type) and issubclass(cls, Material)):
        raise TypeError(f"{cls!r} is not a fenicsgran Material subclass")
    MODELS[cls.name] = cls


def register_problem(spec) -> None:
    """Add a problem under ``spec.name`` (a :class:`~fenicsgran.problems.spec.ProblemSpec`)."""
    from fenicsgran.problems.base import Problem

    if not issubclass(spec.problem, Problem):
        raise TypeError(f"{spec.problem!r} is not a fenicsgran Problem subclass")
    PROBLEMS[spec.name] = spec
