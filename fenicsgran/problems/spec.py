"""What the registry knows of a problem before it is built: :class:`ProblemSpec`."""

from __future__ import annotations

import typing
from dataclasses import dataclass, field


@dataclass(frozen=True)
class ProblemSpec:
    """A problem's registry entry.

    ``problem``: the class (a :class:`~fenicsgran.problems.base.Problem`);
    ``mesh_config`` / ``loading_config``: the dataclasses of ``[mesh]`` and
    ``[loading]``; ``models``: the model names it runs (``default_model`` first
    choice); ``material_defaults``: per model, ``[material]`` values that
    replace the model's defaults for this problem; ``solver_defaults``: the
    same for ``[solver]``; ``driver``: the driver that runs it (``"solid"``:
    Lagrangian displacement, :class:`fenicsgran.simulation.Simulation`;
    ``"flow"``: Eulerian velocity–pressure, :mod:`fenicsgran.flow`); ``check_sections``: a
    function of the resolved ``[mesh]`` and ``[loading]`` that raises
    :class:`~fenicsgran.schema.ConfigError` when their values do not go together (None: no such
    rule), called by :func:`fenicsgran.config.load_config`.
    """

    name: str
    problem: type
    description: str
    mesh_config: type
    loading_config: type
    models: tuple
    default_model: str
    material_defaults: dict = field(default_factory=dict)
    solver_defaults: dict = field(default_factory=dict)
    driver: str = "solid"
    check_sections: typing.Callable | None = None

    def problem_class(self) -> type:
        """The problem class (``problem``)."""
        return self.problem
