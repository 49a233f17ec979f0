"""Biaxial (plane-strain) shear bands against the analytic band angles.

Constant-angle Nikolaevskii cone (seed (2.2), (2.4) map φ, ψ to α, Λ) with a
softening adhesion, unstructured Frontal-Delaunay triangles (size 0.03 m, 22k dofs), P2.  The
measured inclination (to the least compressive direction) must lie within
2.5° of Rudnicki–Rice, evaluated with μ, β, N and ν found in the band at
onset, and at least 4° from the Coulomb angle 45° + φ/2; the band's reported plastic modulus
is the softening's −α h_s.  A contracting cone that collapses
after its peak stops the run there.
"""
import json

import pytest

RR_TOLERANCE_DEG = 2.5
COULOMB_MIN_DISTANCE_DEG = 4.0

CASES = {
    # (φ, ψ): parameters other than the defaults (E, ν, p0, H and mesh size differ too)
    (30.0, 0.0): ["material.E=40e6", "material.nu=0.3", "loading.confining_pressure=80e3"],
    (40.0, 10.0): ["material.E=60e6", "material.nu=0.25", "loading.confining_pressure=120e3"],
}


def band_run(run_cli, outdir, phi, psi, extra, nprocs=1):
    args = ["run", "biaxial", "-o", str(outdir), "--quiet",
            "--set", "material.variant=constant_angles",
            "--set", f"material.phi_deg={phi}", "--set", f"material.psi_deg={psi}",
            "--set", "material.H=50e3", "--set", "material.softening=2e6",
            "--set", "loading.axial_strain=0.01", "--set", "loading.steps=50",
            "--set", "output.xdmf_every=0", "--set", "mesh.size=0.03"]
    for item in extra:
        args += ["--set", item]
    proc = run_cli(args, nprocs=nprocs)
    assert proc.returncode == 0, proc.stdout + proc.stderr
    return json.loads((outdir / "summary.json").read_text())


@pytest.mark.parametrize("phi,psi", list(CASES))
def test_band_inclination_matches_rudnicki_rice(run_cli, tmp_path, phi, psi):
    summary = band_run(run_cli, tmp_path, phi, psi, CASES[(phi, psi)])
    res = summary["results"]
    assert summary["converged"]
    measured = res["band_inclination_deg"]
    pred = res["predicted_inclination_deg"]
    assert pred["coulomb"] == pytest.approx(45 + phi / 2)
    assert pred["roscoe"] == pytest.approx(45 + psi / 2)
    assert pred["arthur"] == pytest.approx(45 + (phi + psi) / 4)
    # onset values in the band are those of the constant-angle cone
    assert res["onset"]["phi_deg"] == pytest.approx(phi, abs=1e-6)
    assert res["onset"]["psi_deg"] == pytest.approx(psi, abs=1e-6)
    assert abs(measured - pred["rudnicki_rice"]) <= RR_TOLERANCE_DEG, (measured, pred)
    assert abs(measured - pred["coulomb"]) >= COULOMB_MIN_DISTANCE_DEG, (measured, pred)
    # the band as it forms (the first loading.formation_strain after the onset) is the one
    # Rudnicki–Rice's bifurcation describes
    forming = res["band_at_formation"]
    eps0 = res["onset"]["axial_strain"]
    window = summary["config"]["loading"]["formation_strain"]
    assert forming["axial_strain"] == pytest.approx([eps0, eps0 + window])
    assert abs(forming["inclination_deg"] - pred["rudnicki_rice"]) <= RR_TOLERANCE_DEG, (
        forming, measured, pred)
    # the band's plastic modulus is the adhesion softening's h = -α h_s while it softens; the
    # admissibility h <= h_crit and the warning follow it
    onset, mat = res["onset"], summary["config"]["material"]
    G = mat["E"] / (2 * (1 + mat["nu"]))
    assert onset["hardening_over_G"] == pytest.approx(-onset["friction"] * mat["softening"] / G,
                                                      rel=1e-6)
    admissible = onset["hardening_over_G"] <= onset["critical_hardening_over_G"]
    assert onset["band_admissible"] is admissible
    assert ("admissibility_warning" in res) is not admissible
    # a single sharp band: the field is strongly concentrated
    assert res["band"]["sharpness"] > 3.0
    assert (tmp_path / "band_field.png").exists() and (tmp_path / "stress_strain.png").exists()


NOISE = ["mesh.weak_zone_size=0", "mesh.strength_noise=0.03", "mesh.strength_noise_length=0.1"]


@pytest.mark.heavy
@pytest.mark.parametrize("phi,psi", list(CASES))
def test_random_imperfection_alone_gives_the_rudnicki_rice_band(run_cli, tmp_path, phi, psi):
    """No weak corner, a 3 % random field of the strength (ℓ = 0.1 m): the specimen chooses
    where its band starts, and it still forms one sharp band within 2.5° of Rudnicki–Rice."""
    res = band_run(run_cli, tmp_path, phi, psi, CASES[(phi, psi)] + NOISE)["results"]
    measured, rr = res["band_inclination_deg"], res["predicted_inclination_deg"]["rudnicki_rice"]
    assert res["localized"] and res["band"]["sharpness"] > 3.0
    assert abs(measured - rr) <= RR_TOLERANCE_DEG, (measured, rr)


@pytest.mark.heavy
def test_random_imperfection_is_the_same_on_two_ranks(run_cli, mpirun_cmd, tmp_path):
    """The field is a function of the position: 2 ranks give the serial peak and band."""
    res = {n: band_run(run_cli, tmp_path / f"np{n}", 30.0, 0.0, CASES[(30.0, 0.0)] + NOISE,
                       nprocs=n)["results"] for n in (1, 2)}
    assert res[2]["peak_axial_stress"] == pytest.approx(res[1]["peak_axial_stress"], rel=1e-6)
    assert res[2]["band_inclination_deg"] == pytest.approx(res[1]["band_inclination_deg"],
                                                           abs=0.05)   # the scan's step: 0.02°


CONTRACTING = ["material.H=300e3", "material.softening=2.5e7", "material.viscosity=2e6",
               "mesh.weak_zone_strength=0.8", "loading.axial_strain=0.02", "loading.steps=270"]
"""The material of the 3D band case (demos/cylinder_band_3d.toml): a loose, cemented, contracting
cone; steps of the Perzyna bound η/Δt ≥ 2 α h_s."""


@pytest.mark.heavy
@pytest.mark.parametrize("phi,psi", [(30.0, -20.0), (35.0, -20.0), (30.0, -30.0)])
def test_contracting_cone_band_matches_rudnicki_rice_in_plane_strain(run_cli, tmp_path, phi, psi):
    """The cone whose 3D band lies 3–4° below Rudnicki–Rice (docs/cylinder_localization.md)
    forms its plane-strain band within 2.5° of Rudnicki–Rice for the onset state in the band:
    the 3D offset is not in the model, its contracting flow rule or the prediction."""
    summary = band_run(run_cli, tmp_path, phi, psi, CONTRACTING)
    res = summary["results"]
    measured, pred = res["band_inclination_deg"], res["predicted_inclination_deg"]
    assert res["onset"]["dilatancy"] < 0.0   # a contracting flow at onset (Λ < 0)
    assert res["localized"] and res["band"]["sharpness"] > 3.0
    assert abs(measured - pred["rudnicki_rice"]) <= RR_TOLERANCE_DEG, (measured, pred)


def test_a_contracting_cone_that_collapses_stops_there(run_cli, tmp_path):
    """A contracting cone (ψ = −20°, Λ < 0) compacts without bound once its adhesion has
    softened away: the axial stress falls through the confining pressure and the run, if taken
    on, reaches ε_v ≈ −10⁸.  It stops at the first step whose axial stress is ≤ p0 after the
    peak, reports the state there and keeps the band of what came before."""
    args = ["run", "biaxial", "-o", str(tmp_path), "--quiet",
            "--set", "material.variant=constant_angles", "--set", "material.phi_deg=30",
            "--set", "material.psi_deg=-20", "--set", "material.H=300e3",
            "--set", "material.softening=2.5e7", "--set", "material.viscosity=2e6",
            "--set", "loading.axial_strain=0.03", "--set", "loading.steps=200",
            "--set", "mesh.size=0.1", "--set", "output.xdmf_every=0"]
    proc = run_cli(args)
    assert proc.returncode == 0, proc.stdout + proc.stderr
    s = json.loads((tmp_path / "summary.json").read_text())
    r = s["results"]
    assert s["stop_reason"].startswith("collapse")
    rows = (tmp_path / "history.csv").read_text().splitlines()
    header = rows[0].split(",")
    last, before = (dict(zip(header, row.split(","))) for row in (rows[-1], rows[-2]))
    p0 = r["confining_pressure"]
    assert float(last["axial_stress"]) <= p0 < float(before["axial_stress"])
    assert float(last["axial_strain"]) < 0.03
    assert r["collapse"]["axial_stress"] == pytest.approx(float(last["axial_stress"]), rel=1e-9)
    assert -0.1 < r["collapse"]["volume_strain"] < 0.0
    assert r["peak_axial_stress"] > 2 * p0


def test_a_formation_window_shorter_than_a_step_still_measures_the_forming_band(tmp_path):
    """Onset at the peak, and ``loading.formation_strain`` (2e-5) below one step's axial strain
    (2e-4): the first step after the peak is in the window all the same (it used to be empty,
    and the run died in its results without a summary)."""
    import json

    from fenicsgran import cli

    code = cli.main(["run", "biaxial", "-o", str(tmp_path), "--quiet",
                     *sum((["--set", o] for o in (
                         "material.variant=constant_angles", "material.phi_deg=30",
                         "material.psi_deg=0", "material.H=50e3", "material.softening=2e6",
                         "loading.axial_strain=0.01", "loading.steps=50", "mesh.size=0.05",
                         "loading.formation_strain=2e-5", "output.xdmf_every=0",
                         "output.plots=false")), [])])
    assert code == 0
    r = json.loads((tmp_path / "summary.json").read_text())["results"]
    assert r["onset"]["criterion"] == "peak"
    forming = r["band_at_formation"]
    assert forming["axial_strain"][1] - forming["axial_strain"][0] == pytest.approx(2e-5)
    assert forming["inclination_deg"] is not None and forming["sharpness"] > 1.0


def test_the_band_keys_are_there_when_no_band_was_measured(tmp_path):
    """A run that ends before any onset (ε = 1e-4) had no ``localized``, ``band`` or
    ``band_at_formation`` key at all, so that a script reading them raised KeyError; they are
    now there, false or null, as in every other path."""
    import json

    from fenicsgran import cli

    code = cli.main(["run", "biaxial", "-o", str(tmp_path), "--quiet",
                     *sum((["--set", o] for o in (
                         "loading.axial_strain=1e-4", "loading.steps=3", "mesh.size=0.25",
                         "output.plots=false")), [])])
    assert code == 0
    r = json.loads((tmp_path / "summary.json").read_text())["results"]
    assert r["localized"] is False and r["onset"] is None
    for key in ("band_inclination_deg", "band", "band_at_formation", "predicted_inclination_deg"):
        assert key in r and r[key] is None, key
