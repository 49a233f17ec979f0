# # Triaxial compression of a glass-bead cylinder, calibrated from the grains
#
# This demo takes the grain properties of glass beads (interparticle friction
# μ = 0.3, Poisson ratio ν = 0.2), maps them to the parameters of the
# Nikolaevskii model with the closed forms for a random packing of frictional
# Hertz–Mindlin spheres (seed `micromechanics-frictional-spheres`; the mapping
# is printed), and compresses a cylinder (D = 1 m, H = 2 m) under a confining
# pressure of 100 kPa between smooth platens.  Axisymmetric by default.
#
# `--3d` runs the solid cylinder on tetrahedra, with the material and imperfection that form
# one planar shear band in it (docs/cylinder_localization.md, "Sixth series"): a loose,
# contracting, cemented granular material (the constant-angle cone, φ = 30°, ψ = −20°, an
# adhesion of 300 kPa that softens to 0), seeded by a weak cube at the bottom edge.  The band's
# inclination is printed beside Rudnicki–Rice's for the state at onset; `band_field.png` shows
# the plastic strain after onset on the vertical section through the band normal, with both
# lines.  About 4–7 min on 2 cores (124k dofs, 274 steps).
#
#     mpirun -n 2 .venv/bin/python demos/cylinder_compression.py [--3d] [--short] [-o DIR]

# +
import argparse
from pathlib import Path

from mpi4py import MPI

from fenicsgran.logs import setup_logging
from fenicsgran.config import load_config
from fenicsgran.micromechanics import calibrate_nikolaevskii, format_calibration
from fenicsgran.run import execute

parser = argparse.ArgumentParser(description="cylinder compression demo")
parser.add_argument("-o", "--outdir", default=None)
parser.add_argument("--3d", dest="solid", action="store_true", help="solid cylinder (tetrahedra)")
parser.add_argument("--short", action="store_true", help="coarse mesh, few steps (CI)")
args = parser.parse_args()
comm = MPI.COMM_WORLD
outdir = args.outdir or ("results/cylinder_3d" if args.solid else "results/cylinder")
# -

# ## Calibration
#
# The grain model's inelastic range is a few Δ0 ≈ 7e-4 of strain, so the
# critical-state dilation e_p* is set to 1 %, a laboratory value, rather than
# taken from the grains (the calibration prints why).

if not args.solid:
    cal = calibrate_nikolaevskii(0.3, 0.2, confining_pressure=100e3, ep_star=0.01)
    if comm.rank == 0:
        print(format_calibration(cal))
    config_file = None
    overrides = [f"material.{k}={v!r}" if not isinstance(v, str) else f'material.{k}="{v}"'
                 for k, v in cal["material"].items()]
    overrides += ["loading.confining_pressure=100e3", "loading.axial_strain=0.02",
                  "loading.steps=60"]
# -

# ## The 3D band
#
# The calibrated glass beads dilate; in axisymmetric compression such a cone gives a diffuse
# zone, not a band, on any mesh this demo can afford (for a cone with ψ = 0, Rudnicki–Rice
# need a softening modulus below −0.29 G in axisymmetric compression).  A contracting cone
# (ψ < 0, Λ < 0) needs only −0.08 G, which the adhesion softening (α h_s/G ≈ 0.7) passes
# from first yield: the band forms at the peak.  The weak cube (side 0.15 m, strength 0.8)
# sits at the bottom edge, so the band has one way to go, up across the specimen.  The run
# ends at ε = 1.3 %, 0.25 % after the peak: with a constant contraction rate the band goes on
# compacting, and later the specimen collapses.  The case is `demos/cylinder_band_3d.toml`.
# The band is not quite a plane: `band_strips.png` shows its dip in five strips along the
# strike, steeper in the middle than where it runs out on the lateral surface.

if args.solid:
    config_file, overrides = Path(__file__).with_name("cylinder_band_3d.toml"), []
if args.short:
    overrides += ["mesh.size=0.08" if not args.solid else "mesh.size=0.25",
                  "loading.steps=12", "loading.axial_strain=0.006", "output.xdmf_every=0"]
cfg = load_config("cylinder", file=config_file, overrides=overrides)
setup_logging(quiet=False, rank=comm.rank)

# ## Run and results
#
# `stress_strain.png`, `volume_strain.png` and `lateral_bulging.png` are the
# curves of the triaxial test; `cylinder.xdmf` has the fields (in the
# axisymmetric case on the meridian r ≥ 0: use ParaView's *Rotational
# Extrusion* filter to see the cylinder).

summary = execute(cfg, outdir, comm)
if comm.rank == 0:
    r = summary["results"]
    print(f"\npeak axial stress {r['peak_axial_stress'] / 1e3:.1f} kPa at axial strain "
          f"{r['peak_axial_strain']:.4f} (Coulomb (6.5) for the cone's φ = "
          f"{r['friction_angle_deg']:.1f}°: {r['coulomb_peak_axial_stress'] / 1e3:.1f} kPa)")
    if args.solid and r.get("band_shape") == "planar":
        print(f"planar band: inclination {r['band_inclination_deg']:.1f}° to the horizontal "
              f"(Rudnicki–Rice {r['predicted_inclination_deg']['rudnicki_rice']:.1f}° for the "
              f"onset state N = {r['onset']['N']:.3f}), azimuth "
              f"{r['planar_band']['azimuth_deg']:.0f}°, sharpness "
              f"{r['planar_band']['sharpness']:.2f}")
        dips = " / ".join("–" if s["inclination_deg"] is None else f"{s['inclination_deg']:.1f}°"
                          for s in r["planar_band"]["across_strike"])
        print(f"its dip in five strips along the strike (band_strips.png): {dips}")
    elif args.solid:
        print(f"band shape: {r.get('band_shape')} (no planar band measured)")
