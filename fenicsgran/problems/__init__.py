"""Boundary-value problems, one module each; :data:`PROBLEMS` maps a name to its spec.

A problem module defines its ``[mesh]`` and ``[loading]`` config dataclasses and
a class built from ``(cfg, comm)`` that supplies: ``mesh``, ``formulation``,
``degree``, ``quadrature_degree``, ``initial_stress()``, ``strength_factor()``,
``dirichlet(V)``, ``external_work(v)``, ``time_span()``, ``set_load(t)``,
``start(sim)``, ``observe(sim)`` (one history row, collective),
``progress(row)`` (a short text) and ``results(sim)`` (the summary's
``results``, collective), plus ``plots(writer)``.  It never knows which model
it runs.
"""
from __future__ import annotations

from dataclasses import dataclass, field
import importlib


@dataclass(frozen=True)
class ProblemSpec:
    name: str
    module: str
    description: str
    mesh_config: type
    loading_config: type
    models: tuple
    default_model: str
    material_defaults: dict = field(default_factory=dict)
    solver_defaults: dict = field(default_factory=dict)

    def problem_class(self):
        return getattr(importlib.import_module(self.module), "PROBLEM")


def _specs():
    from . import biaxial, couette, cylinder, hopper, inclined_plane, shear_layer
    return {s.name: s for s in (biaxial.SPEC, inclined_plane.SPEC, cylinder.SPEC, shear_layer.SPEC,
                                couette.SPEC, hopper.SPEC)}


PROBLEMS = _specs()
