# # A shear band in a plane-strain biaxial test of dense sand
#
# This demo compresses a 1 m × 2 m specimen of dense sand between smooth
# platens under a confining pressure of 100 kPa, with the Perzyna-regularized
# Nikolaevskii model (seed `nikolaevskii-1975-work-hardening-coulomb-medium`):
# a Drucker–Prager cone √J2 + α(σ_m − H) = 0 whose friction α falls from its
# dense-sand value α0 to the critical-state value α* as the sand dilates
# (eq. 4.4), with the dilatancy rate Λ(α) of eq. (4.3) vanishing at α*.
#
# The friction softening makes the homogeneous deformation unstable after the
# peak; a small weak square in the lower-left corner picks where a single band
# starts.  The run measures the band's inclination to the least compressive
# principal direction (horizontal here) and sets it beside the Coulomb,
# Roscoe, Arthur and Rudnicki–Rice predictions, with the friction, dilatancy
# and stress state found in the band when localization sets in.
#
# Run it on two ranks (``--short`` is the quick mode used by the tests):
#
#     mpirun -n 2 .venv/bin/python demos/biaxial_shear_band.py [-o results/demo] [--short]

# +
import argparse
import os

from mpi4py import MPI

from fenicsgran.logs import setup_logging
from fenicsgran.config import load_config
from fenicsgran.run import execute

here = os.path.dirname(os.path.abspath(__file__))
parser = argparse.ArgumentParser(description="biaxial shear-band demo")
parser.add_argument("-o", "--outdir", default="results/biaxial_demo")
parser.add_argument("--short", action="store_true", help="coarse mesh, few steps (CI)")
args = parser.parse_args()
comm = MPI.COMM_WORLD
# -

# ## Configuration
#
# `biaxial.toml` next to this script holds the parameters (SI units, tension
# positive inside the code; the confining pressure is given compression
# positive).  The short mode only coarsens the mesh and the loading.

overrides = []
if args.short:
    overrides = ["mesh.size=0.08", "loading.steps=40", "loading.axial_strain=0.024",
                 "output.xdmf_every=0"]
cfg = load_config("biaxial", file=os.path.join(here, "biaxial.toml"), overrides=overrides)
setup_logging(quiet=False, rank=comm.rank)

# ## Run
#
# `execute` builds the gmsh specimen, the P2 displacement space and the
# quadrature-point history, then steps the axial displacement with PETSc SNES
# (Newton with the consistent tangent of the closed-form cone return) and
# writes `biaxial.xdmf`, `history.csv`, `summary.json` and the plots.

summary = execute(cfg, args.outdir, comm)

# ## What to look at
#
# * `stress_strain.png`: peak, softening to the critical state; the dot marks
#   the onset of localization.
# * `volume_strain.png`: elastic contraction, then dilation while the band forms.
# * `band_field.png`: plastic shear strain accumulated after onset, with the
#   measured band line; `band_scan.png` the sharpness score over the angle.
# * `biaxial.xdmf` in ParaView: colour by `equivalent_plastic_strain` or
#   `plastic_strain_rate` (last time step) to see the band.

if comm.rank == 0:
    res = summary["results"]
    print(f"\nmesh: {summary['mesh']['cells']} cells, {summary['mesh']['dofs']} dofs on "
          f"{summary['mpi_ranks']} rank(s); {summary['steps']} steps, "
          f"{summary['newton_iterations']} Newton iterations, {summary['wall_time_s']:.1f} s")
    print(f"peak axial stress: {res['peak_axial_stress'] / 1e3:.1f} kPa "
          f"(confining {res['confining_pressure'] / 1e3:.0f} kPa)")
    if res.get("band_inclination_deg") is not None:
        print(f"measured band inclination: {res['band_inclination_deg']:.1f}°")
        for name, value in res["predicted_inclination_deg"].items():
            print(f"  {name:14s} {value:.1f}°")
        on = res["onset"]
        print(f"onset at axial strain {on['axial_strain']:.4f}: α = {on['friction']:.3f}, "
              f"Λ = {on['dilatancy']:.3f}, N = {on['N']:.3f}")
