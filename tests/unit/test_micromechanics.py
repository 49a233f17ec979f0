"""Grain-scale closed forms (seed micromechanics-frictional-spheres) and the Nikolaevskii
calibration.

Printed glass values (μ = 0.3, ν = 0.2) are checked with the tolerance their
printed rounding allows (half a unit of the last printed digit) unless the
seed's number is itself a quotient of rounded numbers (𝓡, 𝓙, 3.08) or
truncated (Δ*_ext/Δ0); those cases say so.  The orientation averages that
the seed evaluates in closed form are recomputed here by quadrature over the
contact sphere of the Love stress with the contact laws (4), (5) in physical
units, independent of the module.
"""
from __future__ import annotations

import math
import tomllib

import numpy as np
import pytest
from scipy.special import roots_legendre

from fenicsgran import micromechanics as mm
from fenicsgran.config import check_fields, load_config
from fenicsgran.materials.nikolaevskii import NikolaevskiiConfig, NikolaevskiiPerzyna
from fenicsgran.materials import point

MU, NU = 0.3, 0.2
GLASS = mm.FrictionalSpheres(MU, NU)


def half_unit(printed: str) -> float:
    """Half a unit of the last digit of a printed decimal: '0.08' -> 0.005."""
    decimals = len(printed.split(".")[1])
    return 0.5 * 10.0 ** (-decimals)


# --------------------------------------------------------------------------- independent quadrature
class Packing:
    """Love-formula stress of an isotropic contact distribution under the average strain.

    Physical units; seed §2.1–2.2: u = (D/2)E·α, δ = −u·α (approach of the
    contact point), s = u − (u·α)α, P = M(6δ/D)^{3/2}, T = K s elastic or μP
    sliding, t = −(nD/2)(k/4π)∫(Pα − T)⊗α dΩ.
    """

    def __init__(self, G=29e9, nu=NU, mu=MU, D=1e-3, k=6.0, v=0.64, n_theta=64, n_phi=32):
        self.G, self.nu, self.mu, self.D, self.k, self.v = G, nu, mu, D, k, v
        self.n = 6 * v / (math.pi * D**3)
        self.M = 2 * G * D**2 / (9 * math.sqrt(3) * (1 - nu))
        x, w = roots_legendre(n_theta)                    # x = cos θ on [−1, 1]
        phi = 2 * math.pi * np.arange(n_phi) / n_phi      # periodic trapezoid
        X, PHI = np.meshgrid(x, phi, indexing="ij")
        S = np.sqrt(1 - X**2)
        self.alpha = np.stack([S * np.cos(PHI), S * np.sin(PHI), X], axis=-1)
        self.weight = np.outer(w, np.full(n_phi, 2 * math.pi / n_phi))   # dΩ = dx dφ

    @staticmethod
    def strain(Delta, gamma):
        """E of axisymmetric loading: Δ = −(E33 + 2E11), γ = −(E33 − E11)/2."""
        E11 = -(Delta - 2 * gamma) / 3
        return np.diag([E11, E11, E11 - 2 * gamma])

    def contacts(self, E):
        a = self.alpha
        u = 0.5 * self.D * a @ E.T
        un = np.sum(u * a, axis=-1)
        delta = -un
        s = u - un[..., None] * a
        P = self.M * np.clip(6 * delta / self.D, 0, None) ** 1.5
        K = (2 ** (5 / 3) * self.G ** (2 / 3) * (3 * (1 - self.nu) * self.D * P) ** (1 / 3)
             / (2 - self.nu))
        return P, K[..., None] * s

    def stress(self, Delta, gamma, part="all"):
        P, T = self.contacts(self.strain(Delta, gamma))
        a = self.alpha
        F = {"all": P[..., None] * a - T, "N": P[..., None] * a, "T": -T}[part]
        integrand = np.einsum("...i,...j->...ij", F, a)
        return (-(self.n * self.D / 2) * (self.k / (4 * math.pi))
                * np.einsum("ij,ij...->...", self.weight, integrand))

    def p_q(self, Delta, gamma, part="all"):
        t = self.stress(Delta, gamma, part)
        return -np.trace(t) / 3, -(t[2, 2] - t[0, 0]) / 2

    def slip_utilization(self, Delta, gamma):
        """max over contacts of |T|/(μP) for the elastic tangential law."""
        P, T = self.contacts(self.strain(Delta, gamma))
        return float(np.max(np.linalg.norm(T, axis=-1) / (self.mu * P)))


PACK = Packing()
P_CONF = 1.0e5


@pytest.fixture(scope="module")
def delta0():
    return mm.isotropic_volume_strain(P_CONF, PACK.G, PACK.nu, PACK.k, PACK.v)


# --------------------------------------------------------------------------- printed glass values
@pytest.mark.parametrize("name, printed", [
    ("gamma_com", "0.08"),      # (13)
    ("delta_com", "0.99"),      # (14)
    ("gamma_ext", "-0.07"),     # (15), corrected (5ρ̃−2)√(ρ̃−1)
    ("qN_com", "0.148"),        # (22)
    ("qT_com", "0.197"),        # (23)
    ("qN_ext", "-0.122"),
    ("qT_ext", "-0.163"),
    ("xi", "0.345"),            # (28)
])
def test_printed_glass_values(name, printed):
    assert getattr(GLASS, name) == pytest.approx(float(printed), abs=half_unit(printed))


def test_mu_hat_and_slip_ratios():
    assert GLASS.mu_hat == pytest.approx(0.225, abs=1e-15)
    assert GLASS.rho == pytest.approx((1 - 0.225) / 0.45)
    assert GLASS.rho_tilde == pytest.approx((1 + 0.225) / 0.45)


def test_delta_ext_printed_truncated():
    # (16) Δ*_ext/Δ0 = (−γ*_ext/Δ0)(6ρ̃ − 2) with the corrected (15), evaluated here: 0.996…;
    # the seed prints 0.99, truncated, not rounded
    rt = GLASS.rho_tilde
    gamma = -(2 / 3) * ((5 * rt - 2) * math.sqrt(rt - 1)
                        + 3 * rt**2 * math.asin(math.sqrt(1 / rt))) ** (-2 / 3)
    delta = -gamma * (6 * rt - 2)
    assert GLASS.delta_ext == pytest.approx(delta, rel=1e-12)
    assert 0.99 <= delta < 1.0 and round(delta, 2) == 1.0


def test_printed_eq15_is_ocr_damaged():
    rt = GLASS.rho_tilde
    printed = (2 / 3) * ((5 * rt + 2) * math.sqrt(rt + 1)
                         + 3 * rt**2 * math.asin(math.sqrt(1 / rt))) ** (-2 / 3)
    assert abs(printed - 0.07) > 0.015          # 0.053: not the printed 0.07
    assert -GLASS.gamma_ext == pytest.approx(0.07, abs=0.005)


def test_R_and_J_are_quotients_of_rounded_values():
    # 𝓡 = (q*N/p)/(γ*/Δ0) identically; the seed's 1.85 = 0.148/0.08 and 1.74 = 0.122/0.07
    assert GLASS.R == pytest.approx(GLASS.qN_com / GLASS.gamma_com, rel=1e-13)
    assert GLASS.J == pytest.approx(GLASS.qN_ext / GLASS.gamma_ext, rel=1e-13)
    assert round(round(GLASS.qN_com, 3) / round(GLASS.gamma_com, 2), 2) == pytest.approx(1.85)
    assert round(round(-GLASS.qN_ext, 3) / round(-GLASS.gamma_ext, 2), 2) == pytest.approx(1.74)
    # unrounded: 1.834 and 1.758, within the 0.8 % / 0.7 % rounding error of γ* = 0.08 / 0.07
    assert GLASS.R == pytest.approx(1.85, rel=0.011)
    assert GLASS.J == pytest.approx(1.74, rel=0.011)
    assert 5 * 1.85 / 3 == pytest.approx(3.08, abs=0.005)  # App. B's 3.08 is 5𝓡/3 with 𝓡 = 1.85


def test_hardening_moduli():
    assert GLASS.h_com == pytest.approx(3.1, abs=0.05)          # (25), from 5𝓡/3
    assert GLASS.h_ext == pytest.approx(2.9, abs=0.05)
    for g in (0.1, 0.2, 0.3):  # (24) from the full relation (7), (9), (19)
        assert GLASS.hardening_modulus_full(g) == pytest.approx(3.1, abs=0.05)


def test_dilatancy_fit_beta():
    assert mm.fit_dilatancy_beta(0.2) == pytest.approx(-0.8, abs=0.05)       # (32), Fig. 6
    # small-strain limit of (27): Δ^p/Δ0 → −(4/5)(γ^p/Δ0)²
    for g in (1e-3, 3e-3):
        assert mm.plastic_volume_strain(g) / g**2 == pytest.approx(-0.8, rel=2e-3)


def test_exact_slip_angle_differs_from_seed_choice():
    exact = mm.FrictionalSpheres(MU, NU, exact_slip_angle=True)
    assert exact.gamma_com == pytest.approx(0.08, abs=0.005)
    assert abs(exact.xi - 0.345) > 0.005                        # 0.336: the seed used θ* = 45°


# --------------------------------------------------------------- orientation averages by quadrature
def test_isotropic_pressure_eq6(delta0):
    p, q = PACK.p_q(delta0, 0.0)
    assert p == pytest.approx(P_CONF, rel=1e-12)
    assert abs(q) < 1e-9 * P_CONF


@pytest.mark.parametrize("b, c",
                         [(1.0, 0.5), (0.7, 2.0), (1.0, -0.3), (1.0, -0.7), (2.0, -0.4),
                          (1.0, 1e-4)])
def test_pressure_and_shear_closed_forms(b, c):
    D0 = 1e-3                                     # strains scaled to a physical Δ0
    Delta, gamma = (b + c / 3) * D0, c / 6 * D0   # b = Δ − 2γ, c = 6γ
    p_iso, _ = PACK.p_q(D0, 0.0)
    p, _ = PACK.p_q(Delta, gamma)
    assert p / p_iso == pytest.approx(mm.pressure_integral(b, c) / 8.0, rel=1e-10)       # (7)/(8)
    # (9)-(12) are normalized with the pressure of Δ0 at fixed pressure: divide by p, use Δ0
    # from (7)
    d0 = (mm.pressure_integral(b, c) / 8.0) ** (2 / 3)
    _, qN = PACK.p_q(Delta, gamma, "N")
    _, qT = PACK.p_q(Delta, gamma, "T")
    assert qN / p == pytest.approx(mm.normal_shear_ratio(b, c, d0), rel=1e-9, abs=1e-13)  # (9)/(10)
    # (11)/(12)
    assert qT / p == pytest.approx(mm.tangential_shear_ratio(b, c, NU, d0), rel=1e-9, abs=1e-13)


def test_printed_sign_of_eq10_is_wrong():
    b, c = 1.0, -0.3
    d0 = (mm.pressure_integral(b, c) / 8.0) ** (2 / 3)
    printed = 3 / (64 * d0**1.5) * (math.sqrt(b + c) / c * (3 * b * b + 4 * b * c + 4 * c * c)
                                    - 3 * b * b * math.sqrt(-c) * (b + 2 * c) / c**2
                                    * math.asin(math.sqrt(-c / b)))
    Delta, gamma = (b + c / 3) * 1e-3, c / 6 * 1e-3
    p, _ = PACK.p_q(Delta, gamma)
    _, qN = PACK.p_q(Delta, gamma, "N")
    assert abs(printed - qN / p) > 0.1


@pytest.mark.parametrize("branch", ["com", "ext"])
@pytest.mark.parametrize("exact", [False, True])
def test_first_slip_at_confining_pressure(delta0, branch, exact):
    s = mm.FrictionalSpheres(MU, NU, exact_slip_angle=exact)
    gamma = (s.gamma_com if branch == "com" else s.gamma_ext) * delta0
    Delta = (s.delta_com if branch == "com" else s.delta_ext) * delta0
    p, q = PACK.p_q(Delta, gamma)
    assert p == pytest.approx(P_CONF, rel=1e-10)               # (13)-(16) keep the pressure
    util = PACK.slip_utilization(Delta, gamma)
    if exact:
        assert util == pytest.approx(1.0, abs=2e-3)            # first contact just at T = μP
    else:
        assert 1.0 < util < 1.0 + s.mu_hat**2  # θ = 45° is exactly at slip, others slightly over
    # 45° contacts are exactly at the slip limit with the seed's ρ
    ratio = s.rho if branch == "com" else -s.rho_tilde
    if not exact:
        x = math.sqrt(0.5)
        sc = 6 * gamma / delta0
        delta_n = (ratio * sc + sc * x * x)
        assert abs(gamma / delta0) * x * x == pytest.approx(s.mu_hat * delta_n / 6, rel=1e-12)
    xi = (s.xi if branch == "com" else -s.xi_ext)
    assert q / p == pytest.approx(xi, rel=1e-9)                 # (28), (22)+(23)


def test_constant_pressure_path_consistency():
    assert mm.volume_strain_at_constant_pressure(GLASS.gamma_com) == pytest.approx(GLASS.delta_com,
                                                                                   rel=1e-12)
    assert mm.volume_strain_at_constant_pressure(GLASS.gamma_ext) == pytest.approx(GLASS.delta_ext,
                                                                                   rel=1e-12)
    assert GLASS.normal_shear_ratio_at(GLASS.gamma_com) == pytest.approx(GLASS.qN_com, rel=1e-12)
    assert GLASS.normal_shear_ratio_at(GLASS.gamma_ext) == pytest.approx(GLASS.qN_ext, rel=1e-12)
    # κ(0.2): (23)'s 3√6/8 = (4/3)·9√6/32
    assert GLASS.qT_com / GLASS.qN_com == pytest.approx(4 / 3)
    assert GLASS.plastic_shear(GLASS.gamma_com + 0.1) == pytest.approx(0.06)   # (19)


def test_aggregate_moduli_by_quadrature(delta0):
    h = 1e-6 * delta0
    el = mm.aggregate_elastic_moduli(P_CONF, delta0, NU)
    K_num = (PACK.p_q(delta0 + h, 0.0)[0] - PACK.p_q(delta0 - h, 0.0)[0]) / (2 * h)
    G_num = PACK.p_q(delta0, h)[1] / (2 * h)                   # q = 2G γ
    assert el["K"] == pytest.approx(K_num, rel=1e-6)
    assert el["G"] == pytest.approx(G_num, rel=1e-5)
    assert el["nu"] == pytest.approx(NU / (2 * (5 - 3 * NU)), rel=1e-12)
    assert el["E"] / (3 * (1 - 2 * el["nu"])) == pytest.approx(el["K"], rel=1e-12)


# --------------------------------------------------------------------------- potential function
def test_potential_function():
    s = GLASS
    p_hat = 2.0
    assert s.potential(s.xi * p_hat, p_hat, p_hat) == pytest.approx(0.0, abs=1e-14)
    p = np.linspace(0.3, 3.0, 50)
    q = s.potential_q(p, p_hat)
    h = 1e-6
    dq = (s.potential_q(p + h, p_hat) - s.potential_q(p - h, p_hat)) / (2 * h)
    # the curves solve dq/dp = κ1 q/p + κ2 = −dΔ^p/dγ^p (31), (33)
    assert np.allclose(dq, s.kappa1 * q / p + s.kappa2, atol=1e-8)
    assert np.allclose(dq, -s.dilatancy_ratio(q / p), atol=1e-8)
    assert ((s.potential_q(p_hat + h, p_hat) - s.potential_q(p_hat - h, p_hat)) / (2 * h)
            == pytest.approx(0, abs=1e-8))
    # through the origin (κ1 > 0)
    assert s.potential_q(1e-12, p_hat) == pytest.approx(0.0, abs=1e-5)
    assert (s.kappa1 == pytest.approx(1.6 / s.h_com)
            and s.kappa2 == pytest.approx(-1.6 * s.xi / s.h_com))


# --------------------------------------------------------------------------- calibration
def dp_yield(sigma, alpha, H=0.0):
    """√J2 + α(σ_m − H), written out here (tension positive)."""
    sm = np.trace(sigma) / 3
    s = sigma - sm * np.eye(3)
    return math.sqrt(0.5 * np.sum(s * s)) + alpha * (sm - H)


def lambda_43(alpha, alpha_star):
    b = math.sqrt(1 - alpha_star**2)
    return b - math.sqrt(1 + 2 * b * alpha_star - (alpha_star + 2 * b) * alpha)


def model_increment(dgamma_seed, dDelta):
    """(tr dε^p, dγ of the model) from the seed's plastic increments dγ^p, dΔ^p."""
    dE11 = -dDelta / 3 + 2 * dgamma_seed / 3
    dE33 = -dDelta / 3 - 4 * dgamma_seed / 3
    de = np.diag([dE11, dE11, dE33])
    dev = de - np.trace(de) / 3 * np.eye(3)
    return np.trace(de), math.sqrt(2 * np.sum(dev * dev))


@pytest.fixture(scope="module")
def glass_cal():
    return mm.calibrate_nikolaevskii(MU, NU, shear_modulus_grain=29e9, confining_pressure=P_CONF)


def test_first_slip_cone_reproduces_xi(glass_cal):
    alpha = glass_cal["micromechanics"]["alpha_first_slip"]
    p0 = 7.0e4
    # triaxial compression: σ_lat = −p0, σ_ax = −p0 − Δ; find Δ on the cone by bisection
    lo, hi = 0.0, 10 * p0
    for _ in range(200):
        mid = 0.5 * (lo + hi)
        if dp_yield(np.diag([-p0, -p0, -p0 - mid]), alpha) < 0:
            lo = mid
        else:
            hi = mid
    Delta = 0.5 * (lo + hi)
    q_seed, p = Delta / 2, p0 + Delta / 3                       # q = −(t33 − t11)/2
    assert q_seed / p == pytest.approx(GLASS.xi, rel=1e-10)


def test_calibrated_material_is_valid(glass_cal):
    m = glass_cal["material"]
    cfg = NikolaevskiiConfig(**m)
    check_fields("material", cfg)
    cfg.validate()
    assert cfg.critical_friction == pytest.approx(m["alpha_star"], rel=1e-14)
    assert m["alpha_star"] == pytest.approx(2 * MU / (1 + MU**2), rel=1e-14)
    assert m["phi0_deg"] == pytest.approx(math.degrees(math.atan(MU)))
    assert m["H"] == 0.0 and m["variant"] == "hardening"
    assert m["alpha_star"] <= m["alpha0"]


def test_matching_state_and_ep_star(glass_cal, delta0):
    m, mi = glass_cal["material"], glass_cal["micromechanics"]
    a0, a_star = m["alpha0"], m["alpha_star"]
    # grain-scale state with mobilized cone friction α0: q/p = (√3/2)α0 = ξ + h γ^p/Δ0 (29)
    gp = ((math.sqrt(3) / 2) * a0 - GLASS.xi) / GLASS.h_com
    dg = 1e-7
    tr, dgam = model_increment(dg, 2 * GLASS.beta * gp * dg)    # (33): dΔ^p = 2β γ^p dγ^p
    # grain dilatancy = (4.3) at α0
    assert tr / dgam == pytest.approx(lambda_43(a0, a_star), rel=1e-8)
    assert lambda_43(a0, a_star) > 0
    # hardening: grain dα/dγ (model's dγ) equals the model's |dα/dγ| = |α* − α0|/e_p* · Λ(α0)
    da_dgseed = (2 / math.sqrt(3)) * GLASS.h_com / mi["delta0"]
    grain_rate = da_dgseed * dg / dgam
    model_rate = (a0 - a_star) / m["ep_star"] * lambda_43(a0, a_star)
    assert model_rate == pytest.approx(grain_rate, rel=1e-8)
    assert mi["delta0"] == pytest.approx(delta0)
    el = mm.aggregate_elastic_moduli(P_CONF, delta0, NU)
    assert m["E"] == pytest.approx(el["E"]) and m["nu"] == pytest.approx(el["nu"])


def test_pressure_scaling():
    r1 = mm.calibrate_nikolaevskii(MU, NU, confining_pressure=1e5)
    r2 = mm.calibrate_nikolaevskii(MU, NU, confining_pressure=8e5)
    # p^{2/3}
    assert r2["micromechanics"]["delta0"] / r1["micromechanics"]["delta0"] == pytest.approx(4.0)
    assert r2["material"]["ep_star"] / r1["material"]["ep_star"] == pytest.approx(4.0)
    assert r2["material"]["E"] / r1["material"]["E"] == pytest.approx(2.0)  # p^{1/3}
    assert r2["material"]["alpha0"] == pytest.approx(r1["material"]["alpha0"], rel=1e-12)


def test_first_slip_rule():
    with pytest.raises(ValueError, match="α\\* ≤ α0"):
        mm.calibrate_nikolaevskii(MU, NU, alpha0_rule="first_slip")     # glass: 0.398 < 0.550
    # rough grains: 2ξ/√3 > sin 2φ0
    r = mm.calibrate_nikolaevskii(0.65, 0.2, alpha0_rule="first_slip")
    assert r["material"]["alpha0"] == pytest.approx(r["micromechanics"]["alpha_first_slip"])
    NikolaevskiiConfig(**r["material"]).validate()


def test_bad_inputs():
    with pytest.raises(ValueError):
        mm.calibrate_nikolaevskii(1.2, NU)
    with pytest.raises(ValueError):
        mm.calibrate_nikolaevskii(MU, NU, alpha0_rule="nonsense")
    with pytest.raises(ValueError):
        mm.pressure_integral(1.0, -1.5)


def test_calibrated_material_point_triaxial():
    r = mm.calibrate_nikolaevskii(MU, NU, ep_star=0.01, viscosity=1.0)
    m = r["material"]
    assert m["ep_star"] == 0.01
    mat = NikolaevskiiPerzyna(NikolaevskiiConfig(**m))
    res = point.drained_triaxial(mat, P_CONF, -2e-3, 40, 1e-3)
    q = res.deviator
    mobilized = q / math.sqrt(3) / (P_CONF + q / 3)             # √J2/p in triaxial compression
    assert np.max(mobilized) == pytest.approx(m["alpha0"], rel=2e-3)
    assert res.volume_strain[-1] > res.volume_strain[len(q) // 2] # dilating after yield


def test_format_calibration(glass_cal):
    text = mm.format_calibration(glass_cal)
    assert "MODELLING CHOICE" in text and "(28)" in text
    block = text.split("[material]\n", 1)[1].split("\n\n", 1)[0]
    parsed = tomllib.loads(block)
    assert parsed["alpha0"] == pytest.approx(glass_cal["material"]["alpha0"], rel=1e-5)
    assert set(parsed) == set(glass_cal["material"])


@pytest.mark.parametrize("mu_grain,nu_grain", [(MU, NU), (0.3, 0.2), (0.1, 0.0), (0.6, 0.4)])
def test_the_printed_material_table_is_a_config_the_loader_accepts(tmp_path, mu_grain, nu_grain):
    """The [material] block that `fenicsgran calibrate` prints, pasted into a config file, loads
    with the values calibrated (printed to 6 digits, alpha_star and phi0_deg missed the loader's
    α* = sin 2φ0 check by 2.9e-6 at μ = 0.3, ν = 0.2)."""
    cal = mm.calibrate_nikolaevskii(mu_grain, nu_grain, shear_modulus_grain=29e9,
                                    confining_pressure=P_CONF)
    block = mm.format_calibration(cal).split("[material]\n", 1)[1].split("\n\n", 1)[0]
    toml = tmp_path / "pasted.toml"
    toml.write_text('problem = "cylinder"\nmodel = "nikolaevskii"\n[material]\n' + block + "\n")
    material = load_config("cylinder", file=toml).material
    for key, value in cal["material"].items():
        assert getattr(material, key) == value, key
