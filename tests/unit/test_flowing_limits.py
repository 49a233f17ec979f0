"""The models' flowing (critical-state) limits and the generalized friction law (1.8)."""

import math

import numpy as np
import pytest

from fenicsgran.analytic import jenike_conical_half_angle, jenike_plane_half_angle
from fenicsgran.materials.hencky_cone import HenckyCone, HenckyConeConfig
from fenicsgran.materials.nikolaevskii import (
    NikolaevskiiConfig,
    NikolaevskiiPerzyna,
    dilatancy_rate,
)
from fenicsgran.schema import ConfigError


def test_nikolaevskii_flows_at_the_critical_state():
    m = NikolaevskiiPerzyna(NikolaevskiiConfig(phi0_deg=20.0, H=5e3, viscosity=3.0))
    law = m.flowing_limit()
    assert law.friction == pytest.approx(math.sin(math.radians(40.0)), rel=1e-12)  # α* = sin 2φ0
    assert dilatancy_rate(law.friction, m.alpha_star) == pytest.approx(0.0, abs=1e-12)  # Λ(α*) = 0
    assert law.adhesion == 5e3 and law.viscosity == 3.0 and law.density is None


def test_nikolaevskii_constant_angles_must_be_isochoric():
    ok = NikolaevskiiPerzyna(
        NikolaevskiiConfig(
            variant="constant_angles",
            phi_deg=30.0,
            psi_deg=0.0,
            H=2e4,
            softening=1e6,
            H_residual=1e3,
        )
    )
    law = ok.flowing_limit()
    assert law.friction == pytest.approx(math.sin(math.radians(30.0)), rel=1e-12)  # (2.2), Λ = 0
    assert law.adhesion == 1e3  # softened to the residual cone
    dilatant = NikolaevskiiPerzyna(
        NikolaevskiiConfig(variant="constant_angles", phi_deg=30.0, psi_deg=5.0)
    )
    with pytest.raises(ConfigError, match="psi_deg"):
        dilatant.flowing_limit()


def test_hencky_cone_flows_at_rho_star_with_kappa_star():
    m = HenckyCone(HenckyConeConfig(kappa0=0.5, kappa_star=0.3, rho0=1600, rho_star=1280, eta=0.2))
    law = m.flowing_limit()
    assert (law.friction, law.density, law.viscosity, law.adhesion) == (0.3, 1280, 0.2, 0.0)
    assert m.friction(np.array(1280.0)) == pytest.approx(0.3, rel=1e-12)  # ϰ(ρ*) = ϰ*
    assert m.friction(np.array(1100.0)) == pytest.approx(0.3, rel=1e-12)  # below ρ*
    assert m.friction(np.array(1600.0)) == pytest.approx(0.5, rel=1e-12)  # ϰ(ρ0) = ϰ0


def test_generalized_friction_law_reduces_to_the_seed_and_scales_its_slope():
    seed = HenckyCone(HenckyConeConfig(kappa0=0.5, n=0.5))
    general = HenckyCone(HenckyConeConfig(kappa0=0.5, n=0.5, kappa_star=0.2))
    rho = np.linspace(1250.0, 1600.0, 41)
    beta_shape = seed.friction(rho) / 0.5
    np.testing.assert_allclose(general.friction(rho), 0.2 + 0.3 * beta_shape, rtol=1e-13)
    np.testing.assert_allclose(
        general.friction_slope(rho), 0.6 * seed.friction_slope(rho), rtol=1e-13
    )
    # ρ dϰ/dρ against a central difference of ϰ(ρ)
    h = 1e-4
    fd = rho[5:-5] * (general.friction(rho[5:-5] + h) - general.friction(rho[5:-5] - h)) / (2 * h)
    np.testing.assert_allclose(general.friction_slope(rho[5:-5]), fd, rtol=1e-5)


def test_kappa_star_above_kappa0_is_refused():
    from fenicsgran.config import load_config

    with pytest.raises(ConfigError, match="kappa_star"):
        load_config("hopper_flow", overrides=["material.kappa_star=0.6", "material.kappa0=0.5"])


def test_jenike_conical_boundary():
    """θc = 90° − ½ arccos[(1 − sin δ)/(2 sin δ)] − ½[φw + arcsin(sin φw/sin δ)]: hand values,
    monotone in φ_w, no mass flow for walls rougher than the material."""
    d = 40.0
    sd = math.sin(math.radians(d))
    by_hand = (
        90
        - 0.5 * math.degrees(math.acos((1 - sd) / (2 * sd)))
        - 0.5 * (20 + math.degrees(math.asin(math.sin(math.radians(20)) / sd)))
    )
    assert jenike_conical_half_angle(d, 20.0) == pytest.approx(by_hand, rel=1e-12)
    values = [jenike_conical_half_angle(d, w) for w in (0.0, 10.0, 20.0, 30.0)]
    assert all(a > b for a, b in zip(values, values[1:]))
    assert jenike_conical_half_angle(d, 41.0) is None


def test_jenike_plane_chart_is_used_only_where_it_was_read():
    """The plane-flow chart values (δ = 40°: 50°, 34.5°, 20° at φ_w = 10°, 20°, 30°), interpolated
    between them, and no value for another δ or outside φ_w = 10°–30°."""
    assert jenike_plane_half_angle(40.0, 10.0) == pytest.approx(50.0)
    assert jenike_plane_half_angle(39.0, 20.0) == pytest.approx(34.5)
    assert jenike_plane_half_angle(41.5, 25.0) == pytest.approx(27.25)
    assert jenike_plane_half_angle(35.0, 20.0) is None
    assert jenike_plane_half_angle(40.0, 5.0) is None
    assert jenike_plane_half_angle(float("nan"), 20.0) is None
    # a wedge flows in mass flow at wider half-angles than a cone of the same δ and φ_w
    assert all(jenike_plane_half_angle(40.0, w) > jenike_conical_half_angle(40.0, w)
               for w in (10.0, 20.0, 30.0))


def test_a_null_jenike_boundary_says_why():
    """``jenike_note`` beside a null ``jenike_half_angle_deg``: the plane chart's range, a wall
    rougher than the material, a δ below the conical formula's range, no δ; None with a value."""
    from fenicsgran.problems.hopper_flow import jenike_note

    assert jenike_note(40.0, 20.0, "plane") is None
    assert jenike_note(40.0, 20.0, "conical") is None
    assert "40° ± 2°" in jenike_note(30.0, 20.0, "plane")
    assert "no mass flow" in jenike_note(30.0, 31.0, "conical")
    assert "19.5°" in jenike_note(18.0, 10.0, "conical")
    assert "no effective friction" in jenike_note(None, 10.0, "conical")
