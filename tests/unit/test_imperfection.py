"""The random strength field: unit variance, the Gaussian correlation of its length, a function
of the position only, and what the biaxial test puts on its cells."""
import numpy as np
import pytest
from mpi4py import MPI

from fenicsgran.imperfection import gaussian_random_field, strength_noise

LENGTH = 0.1


def grid(n, side, gdim):
    """n^gdim points of a regular grid on [0, side]^gdim."""
    axes = np.meshgrid(*[np.linspace(0.0, side, n)] * gdim, indexing="ij")
    return np.column_stack([a.ravel() for a in axes])


@pytest.mark.parametrize("gdim", [2, 3])
def test_field_has_zero_mean_and_unit_variance_over_a_large_domain(gdim):
    n = 250 if gdim == 2 else 50
    x = grid(n, 40 * LENGTH, gdim)
    g = gaussian_random_field(x, LENGTH, seed=3)
    assert abs(g.mean()) < 0.05
    assert g.var() == pytest.approx(1.0, abs=0.08)


def test_correlation_at_a_lag_is_the_gaussian_of_the_length():
    """Spatial average of g(x) g(x + r e_x) against exp(−r²/(2 ℓ²)) at r = ℓ/2, ℓ, 2ℓ, over 8
    seeds (the Monte Carlo error of 256 modes is about 1/√256 per seed).  The grid's spacing
    is ℓ/4, so a lag is a shift of the grid."""
    n, spacing = 160, LENGTH / 4
    x = grid(n, (n - 1) * spacing, 2)
    fields = [gaussian_random_field(x, LENGTH, s).reshape(n, n) for s in range(8)]
    for lag in (0.5, 1.0, 2.0):
        k = int(round(lag * LENGTH / spacing))
        corr = np.mean([np.mean(g[:-k] * g[k:]) for g in fields])
        assert corr == pytest.approx(np.exp(-0.5 * lag**2), abs=0.05), lag


def test_field_depends_on_the_position_only():
    """Any subset of points, in any order (a partition of the cells over ranks), sees the same
    values; another seed gives another field."""
    x = np.random.default_rng(0).uniform(0.0, 1.0, size=(500, 3))
    g = gaussian_random_field(x, LENGTH, seed=7)
    perm = np.random.default_rng(1).permutation(500)[:200]
    assert np.array_equal(gaussian_random_field(x[perm], LENGTH, seed=7), g[perm])
    assert np.corrcoef(g, gaussian_random_field(x, LENGTH, seed=8))[0, 1] < 0.3


def test_strength_factor_is_clipped_to_three_amplitudes():
    a = 0.2
    x = grid(200, 4.0, 2)
    s = strength_noise(x, a, LENGTH, seed=1)
    lo, hi = 1.0 - 3.0 * a, 1.0 + 3.0 * a
    assert s.min() >= lo and s.max() <= hi
    assert np.count_nonzero((s == lo) | (s == hi)) > 0     # the tail beyond 3a was cut
    assert s.std() == pytest.approx(a, rel=0.15)


def test_biaxial_cells_carry_the_weak_zone_times_the_field():
    from fenicsgran import registry
    from fenicsgran.config import load_config
    a, ell, seed = 0.05, 0.15, 4
    cfg = load_config("biaxial", overrides=["mesh.size=0.1", f"mesh.strength_noise={a}",
                                            f"mesh.strength_noise_length={ell}",
                                            f"mesh.strength_noise_seed={seed}"])
    problem = registry.build_problem(cfg, MPI.COMM_WORLD)
    S = problem.strength.function_space
    mid = S.tabulate_dof_coordinates()[:, :2]
    expected = strength_noise(mid, a, ell, seed)
    weak = problem.cell_tags.indices[problem.cell_tags.values == problem.geo.WEAK_ZONE]
    expected[weak] *= cfg.mesh.weak_zone_strength
    assert len(weak) > 0
    assert np.allclose(problem.strength.x.array, expected, rtol=1e-14)
    assert problem.output_fields(None)["strength_factor"] is problem.strength
    plain = registry.build_problem(load_config("biaxial", overrides=["mesh.size=0.1"]),
                                   MPI.COMM_WORLD)
    assert set(np.unique(plain.strength.x.array)) == {cfg.mesh.weak_zone_strength, 1.0}
    assert plain.output_fields(None) == {}
