"""Pieces shared by the 1D column problems (inclined plane, shear layer, Couette)."""
from __future__ import annotations

import numpy as np

from fenicsgran.problems.base import SolidProblem

DEFAULT_DENSITY = 1600.0
"""Density (kg/m³) of a column whose model declares none (the Nikolaevskii model)."""


class ColumnProblem(SolidProblem):
    """Helpers of a column (stress-free start and no weak zone: the base defaults): nodal profiles."""

    def _density0(self):
        """Reference density of the model (kg/m³), or :data:`DEFAULT_DENSITY` for models without one."""
        return self.material.reference_density or DEFAULT_DENSITY

    def _velocity(self, sim):
        """v = (u − u_{n−1})/Δt of the step just taken (m/s, or rad/s for a rotation), into self._v."""
        return sim.step_velocity(self._v.x.array)

    def _gather_sorted(self, *arrays):
        """Concatenate the ranks' owned arrays, sorted by the first (the same on all ranks)."""
        cat = [np.concatenate(self.comm.allgather(np.asarray(a))) for a in arrays]
        order = np.argsort(cat[0], kind="stable")
        return [c[order] for c in cat]

    @staticmethod
    def _crossing(x, values, level, rising):
        """First x at which ``values`` crosses ``level`` (linear interpolation), or None."""
        hit = np.nonzero(values >= level if rising else values <= level)[0]
        if hit.size == 0:
            return None
        i = int(hit[0])
        if i == 0:
            return float(x[0])
        x0, x1, f0, f1 = x[i - 1], x[i], values[i - 1], values[i]
        return float(x0 + (level - f0) * (x1 - x0) / (f1 - f0)) if f1 != f0 else float(x1)
