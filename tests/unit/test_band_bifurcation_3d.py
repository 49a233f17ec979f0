"""Rudnicki–Rice's band against the bifurcation of the Nikolaevskii cone's own stress update,
over every band normal of the hemisphere.

`biaxial` and `cylinder` (also in 3D) report Rudnicki–Rice's inclination
(:func:`fenicsgran.analytic.rudnicki_rice_inclination`) for the friction μ = α, the dilatancy
β = Λ, the stress-state parameter N and the Poisson ratio ν found at the onset.  The closed form
rests on a textbook Drucker–Prager tangent and on a band normal in the plane of the extreme
principal axes; ``test_analytic.py`` checks it under those two assumptions.  Here neither is
made: the tangent is the model's own, central differences of ``NikolaevskiiPerzyna.update`` (the
call the FE residual makes) at a stress just outside the cone with η/Δt negligible (the
rate-independent limit), the stress's principal axes are turned away from the coordinate axes,
and the critical hardening modulus h_crit — the largest h = −α h_s at which det(n·D·n) = 0 for
some unit normal n — is searched over the whole hemisphere of normals.

The states: exact axisymmetric compression (N = 1/√3), the onset state of the 3D band demo
(``demos/cylinder_band_3d.toml``: φ = 30°, ψ = −20°, N = 0.54) and one between axisymmetric
compression and plane strain.  (Plane strain itself, N = −2Λ/3, has h_crit > 0, which the
adhesion softening, h = −α h_s ≤ 0, cannot reach.)  In the 3D demo the computed band lies
about 4° below the prediction (``docs/cylinder_localization.md``); this test shows that the
prediction is the bifurcation of the discrete material law in 3D, to 0.01°.
"""
import numpy as np
import pytest
from scipy.optimize import brentq, minimize

from fenicsgran import analytic as an
from fenicsgran.materials.nikolaevskii import NikolaevskiiConfig, NikolaevskiiPerzyna

I3 = np.eye(3)
LATERAL = -100.0e3     # Pa, the least compressive principal stress (tension positive)
ADHESION = 300.0e3     # Pa
DT = 1.0e30            # s: η/Δt = 2e-24 Pa, the rate-independent limit of the Perzyna return
OVERSTRESS = 1.0       # Pa: the base state lies this far outside the cone
STRAIN_STEP = 1.0e-11  # central differences of the stress update


def _material(phi, psi, h):
    """The constant-angle cone of the 3D band demo with the hardening modulus h (Pa, h ≤ 0)."""
    alpha = an.nikolaevskii_parameters_from_angles(phi, psi)[0]
    return NikolaevskiiPerzyna(NikolaevskiiConfig(
        variant="constant_angles", E=50.0e6, nu=0.3, phi_deg=phi, psi_deg=psi, H=ADHESION,
        softening=max(-h / alpha, 0.0), viscosity=2.0e6))


def _rotation():
    """A fixed rotation that takes the principal axes off the coordinate axes."""
    q, _ = np.linalg.qr(np.array([[0.9, -0.3, 0.2], [0.4, 0.8, -0.5], [0.1, 0.6, 0.7]]))
    return q


def _stress_on_the_cone(alpha, N, R):
    """σ on √J2 + α(σ_m − H) = 0 with s_II/√J2 = N and the least compressive stress LATERAL,
    principal axes R[:, 0] (least), R[:, 1] (intermediate), R[:, 2] (most compressive)."""
    d = np.sqrt(4.0 - 3.0 * N**2)
    s = np.array([(-N + d) / 2.0, N, (-N - d) / 2.0])   # s/√J2, s_I ≥ s_II ≥ s_III
    tau = (ADHESION - LATERAL) / (1.0 / alpha - s[0])
    return R @ np.diag(ADHESION - tau / alpha + tau * s) @ R.T


def _tangent(material, sigma0, alpha, outside=True):
    """dσ/dε of ``material.update`` at the strain that takes σ0 OVERSTRESS Pa outside the
    cone along P = s/(2√J2) + α/3 I (or as far inside, for the elastic stiffness)."""
    history = {"eps_p": np.zeros((3, 3)), "gamma_p": np.array(0.0)}
    s = sigma0 - np.trace(sigma0) / 3.0 * I3
    P = s / np.sqrt(2.0 * np.sum(s * s)) + alpha / 3.0 * I3
    eps0 = (1.0 if outside else -1.0) * OVERSTRESS / (material.G + material.K * alpha**2) * P
    base = material.update(eps0, sigma0, history, DT)
    if outside:
        assert float(base["history"]["gamma_p"]) > 0.0
        assert abs(float(base["fields"]["overstress"])) < 1e-6
    D = np.zeros((3, 3, 3, 3))
    for k in range(3):
        for m in range(k, 3):
            E = np.zeros((3, 3))
            E[k, m] += STRAIN_STEP / 2.0   # ε_km = ε_mk: the two add up on the diagonal
            E[m, k] += STRAIN_STEP / 2.0
            column = (material.update(eps0 + E, sigma0, history, DT)["sigma"]
                      - material.update(eps0 - E, sigma0, history, DT)["sigma"])
            D[:, :, k, m] = D[:, :, m, k] = column / (2.0 * STRAIN_STEP)
    return D, base["sigma"]


def _normals(theta, azimuth, R):
    """Unit normals at angle θ from the most compressive axis R[:, 2], azimuth from R[:, 0]."""
    local = np.stack([np.sin(theta) * np.cos(azimuth), np.sin(theta) * np.sin(azimuth),
                      np.cos(theta)], axis=-1)
    return local @ R.T


def _det_ratio(D, C, n):
    """det(n·D·n)/det(n·C·n) for normals n (shape (..., 3))."""
    acoustic = lambda T: np.einsum("...i,ijkl,...l->...jk", n, T, n)  # noqa: E731
    return np.linalg.det(acoustic(D)) / np.linalg.det(acoustic(C))


class _Bifurcation:
    """The smallest det(n·D(h)·n)/det(n·C·n) over the hemisphere, D(h) the model's tangent."""

    THETA = np.radians(np.arange(0.0, 90.01, 1.0))
    AZIMUTH = np.radians(np.arange(0.0, 360.0, 6.0))

    def __init__(self, phi, psi, N):
        self.phi, self.psi = phi, psi
        self.alpha = an.nikolaevskii_parameters_from_angles(phi, psi)[0]
        self.R = _rotation()
        self.sigma0 = _stress_on_the_cone(self.alpha, N, self.R)
        self.C, _ = _tangent(_material(phi, psi, 0.0), self.sigma0, self.alpha, outside=False)
        self.G = _material(phi, psi, 0.0).G
        t, a = np.meshgrid(self.THETA, self.AZIMUTH, indexing="ij")
        self.grid = _normals(t, a, self.R)

    def least(self, h):
        """(min over normals of the determinant ratio, (θ, azimuth) there) at modulus h."""
        D, self.sigma = _tangent(_material(self.phi, self.psi, h), self.sigma0, self.alpha)
        ratio = _det_ratio(D, self.C, self.grid)
        i, j = np.unravel_index(np.argmin(ratio), ratio.shape)
        res = minimize(lambda x: _det_ratio(D, self.C, _normals(x[0], x[1], self.R)),
                       [self.THETA[i], self.AZIMUTH[j]], method="Nelder-Mead",
                       options={"xatol": 1e-9, "fatol": 1e-15})
        return res.fun, res.x

    def critical(self):
        """(h_crit/G, band inclination in deg) of the model's own tangent."""
        # h ≤ 0 only (the adhesion softening): the cases have h_crit < 0
        h = brentq(lambda h: self.least(h)[0], -0.5 * self.G, 0.0, xtol=1e-7 * self.G)
        theta = np.degrees(self.least(h)[1][0]) % 180.0
        return h / self.G, min(theta, 180.0 - theta)   # n and −n: the same band


@pytest.mark.parametrize("phi, psi, N", [
    (30.0, -20.0, 1.0 / np.sqrt(3.0)),   # exact axisymmetric compression
    (30.0, -20.0, 0.54),                 # the 3D band demo's onset state
    (30.0, 0.0, 1.0 / np.sqrt(3.0)),     # the two check sets, triaxial
    (40.0, 10.0, 1.0 / np.sqrt(3.0)),
    (35.0, -20.0, 0.5),                  # between axisymmetric compression and plane strain
])
def test_rudnicki_rice_is_the_bifurcation_of_the_models_tangent_over_all_normals(phi, psi, N):
    alpha, Lam = an.nikolaevskii_parameters_from_angles(phi, psi)
    b = _Bifurcation(phi, psi, N)
    h_crit, theta = b.critical()
    N_state = float(an.stress_state_parameter(b.sigma))
    assert N_state == pytest.approx(N, abs=1e-5)
    # the band plane's inclination to the least compressive direction is the angle of the
    # normal from the most compressive one
    assert theta == pytest.approx(an.rudnicki_rice_inclination(alpha, Lam, N_state, 0.3),
                                  abs=0.01)
    assert h_crit == pytest.approx(an.rudnicki_rice_critical_hardening(alpha, Lam, N_state, 0.3),
                                   abs=1e-5)
