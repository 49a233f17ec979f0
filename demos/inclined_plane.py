# # A granular layer flowing down a rough inclined plane
#
# This demo releases a 1 m layer of sand on a rough plane inclined at 45°,
# above the onset slope α0 = arccot ν0 = 31.5° of its friction ϰ0 = 0.5, with
# the Kelvin–Voigt/Stokes + Hencky-cone model (seed
# `finite-strains-granular-hencky-cone`, §2 and §5).  The layer dilates from
# the bottom up — its density falls from ρ0 to the critical density ρ*, where
# the friction vanishes — and then flows with the quadratic velocity profile
# (5.9).  The computation is at finite strain (total Lagrangian, Hencky's
# logarithmic strain), on a 1D column across the layer: every section of an
# unbounded layer is the same.
#
# The parameters are the seed's Fig. 6 case: R = ρ0 g a0²/(η v0) = 1 with the
# velocity scale v0 = ρ0 g a0²/η = 1.57 m/s (ρ0 = 1600 kg/m³, g = 9.81 m/s²,
# a0 = 1 m, η = 1e4 Pa·s; R only rescales time, t v0/a0), m = 0, ϰ0 = 0.5,
# κ* = ρ0/ρ* = 1.25, n = 0.5; the moduli k = μ = 100 MPa make the particles
# nearly rigid, as the seed's ODE (5.5) assumes.
#
#     mpirun -n 2 .venv/bin/python demos/inclined_plane.py [-o results/inclined_plane] [--short]

# +
import argparse

from mpi4py import MPI

from fenicsgran.logs import setup_logging
from fenicsgran.config import load_config
from fenicsgran.run import execute

parser = argparse.ArgumentParser(description="inclined-plane demo")
parser.add_argument("-o", "--outdir", default="results/inclined_plane")
parser.add_argument("--short", action="store_true", help="short time span (CI)")
args = parser.parse_args()
comm = MPI.COMM_WORLD
# -

# ## Configuration
#
# Defaults of the `inclined_plane` problem with the `hencky_cone` model; the
# run covers 12 s, long enough for the flowing layer to reach ρ* almost
# everywhere.  The short mode stops at 1 s (the dilation front half way up).

overrides = ["loading.duration=1.0", "loading.steps=20", "loading.snapshots=4"] if args.short else \
    ["loading.duration=12.0", "loading.steps=120", "loading.snapshots=6", "output.xdmf_every=10"]
cfg = load_config("inclined_plane", overrides=overrides)
setup_logging(quiet=False, rank=comm.rank)

# ## Run
#
# Pseudo-time steps with PETSc SNES (Newton, critical-point line search); the
# viscous Stokes stress makes every implicit step well posed.

summary = execute(cfg, args.outdir, comm)

# ## What to look at
#
# * `stretch_profiles.png`: κ = ρ0/ρ across the layer at several times (solid)
#   and the seed's ODE (5.5) integrated with scipy (dashed);
# * `velocity_profile.png`: the velocity across the layer and the steady
#   profile (5.9);
# * `inclined_plane.xdmf`: velocity, density, friction ϰ, stress components `stress_xx` …
#   `stress_yz` (tension positive; x along the slope, y across the layer) along the column —
#   in ParaView use *Plot Over Line*.

if comm.rank == 0:
    r = summary["results"]
    print(f"\nonset slope {r['onset_slope_deg']:.2f}° < slope {r['slope_deg']:.0f}°: moving = "
          f"{r['moving']}")
    print(f"surface velocity {r['surface_velocity']:.4f} m/s (steady (5.9): "
          f"{r['steady_surface_velocity']:.4f} m/s)")
    print(f"thickness {r['thickness']:.4f} m (steady a* = {r['steady_thickness']:.4f} m)")
    print(f"relative L2 error against (5.9): {r['steady_profile_rel_error']:.3%}")
