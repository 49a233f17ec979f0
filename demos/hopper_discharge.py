# # Filling a hopper and opening its outlet
#
# A plane-flow wedge hopper (bin 0.4 m wide, converging walls at θ_w = 20° to
# the vertical, outlet D = 0.08 m, fill 0.8 m high) with frictional walls
# (φ_w = 20°) is filled under gravity with the outlet closed, then the
# outlet opens and the fill starts to discharge, with inertia, until the
# material at the outlet has moved D/2.  Hencky-cone model by default
# (`--model nikolaevskii` for the other one), `--conical` for the
# axisymmetric conical hopper, `--wall rough|smooth|frictional`.
#
#     mpirun -n 2 .venv/bin/python demos/hopper_discharge.py [--model M] [--conical] \
#         [--wall W] [--short] [-o DIR]
#
# `--sweep` instead runs a coarse hopper at a series of half-angles and
# reports where the flow pattern changes from mass to funnel flow.

# +
import argparse
import json
import os

from mpi4py import MPI

from fenicsgran.logs import setup_logging
from fenicsgran.config import load_config
from fenicsgran.run import execute

parser = argparse.ArgumentParser(description="hopper discharge demo")
parser.add_argument("-o", "--outdir", default=None)
parser.add_argument("--model", default="hencky_cone", choices=("hencky_cone", "nikolaevskii"))
parser.add_argument("--conical", action="store_true", help="axisymmetric conical hopper")
parser.add_argument("--wall", default="frictional", choices=("rough", "smooth", "frictional"))
parser.add_argument("--short", action="store_true", help="coarse mesh, a short discharge (CI)")
parser.add_argument("--sweep", action="store_true", help="flow pattern against the half-angle")
args = parser.parse_args()
comm = MPI.COMM_WORLD
outdir = args.outdir or ("results/hopper_sweep" if args.sweep else "results/hopper")
setup_logging(quiet=args.sweep, rank=comm.rank)
common = [f"mesh.geometry={'conical' if args.conical else 'plane'}", f'loading.wall="{args.wall}"']
if args.wall == "frictional":   # (the key of the frictional wall only)
    common.append("loading.wall_friction_deg=20")
# -

# ## One discharge
#
# The default mesh (element size 0.02 m, 0.008 m at the outlet) writes the
# fields every 10 steps.  `summary.json` explains itself (see the README):
# the discharge rate, flow pattern, wall stresses, the free surface, the
# filling profile against Janssen, and the Harris near-surface comparison.

if not args.sweep:
    overrides = common + ["mesh.size=0.02", "mesh.outlet_size=0.008", "output.xdmf_every=10"]
    if args.short:
        overrides += ["mesh.size=0.04", "mesh.outlet_size=0.016", "loading.discharge_distance=0.15",
                      "output.xdmf_every=0"]
    cfg = load_config("hopper", model=args.model, overrides=overrides)
    summary = execute(cfg, outdir, comm)
    if comm.rank == 0:
        r = summary["results"]
        unit = "kg/s" if args.conical else "kg/(s·m)"
        print(f"\n{r['stop_reason']} after {summary['steps']} steps "
              f"({summary['wall_time_s']:.0f} s)")
        print(f"discharge rate {r['discharge_rate']:.3g} {unit}, outlet speed "
              f"{r['outlet_speed']:.3g} m/s")
        pattern = (f"{r['flow_pattern']} (moving fraction {r['moving_fraction']:.2f})"
                   if r["flow_pattern"] else f"not classified: {r['flow_pattern_note']}")
        print(f"flow pattern: {pattern}; "
              f"largest wall normal stress {r['wall_normal_stress_max'] / 1e3:.2f} kPa")
        jf = (r["filling"] or {}).get("janssen")
        if jf and jf["K"] is not None:
            print(f"filling: Janssen K = {jf['K']:.3f} fitted (rms {100 * jf['rel_rms']:.2f} %), "
                  "σ_n/σ_v at the wall " + ("n/a" if jf["wall_ratio_K"] is None
                                             else f"{jf['wall_ratio_K']:.3f}"))
        elif jf:
            print(f"filling: no Janssen K ({jf['fit_note']})")
        h = r["harris"]
        if h:
            rate, predicted = h.get("density_rate"), h.get("predicted_density_rate")
            print(f"upper bin against Harris (15): k = {h['k']:.3g} 1/s, A = {h['A']:.3g} m/s, "
                  f"R² = {h['r2']}, ν = {h['nu_deg']:.1f}°; ρ̇/ρ = "
                  f"{float('nan') if rate is None else rate:.3g} 1/s, "
                  + (f"against −k tan ν = {predicted:.3g} 1/s" if predicted is not None
                     else f"no prediction: {h.get('closed_form_note')}"))

# ## Sweep: mass or funnel flow
#
# Coarse hoppers (element 0.04 m) at half-angles from 10° to 50° with the same
# walls; the fill height follows the geometry (0.3 m of bin above the
# converging section, so the fill is smaller for wider hoppers).

if args.sweep:
    from geometries.hopper import transition_height
    rows = []
    angles = [10, 15, 20, 25, 30, 35, 40, 45, 50] if not args.short else [15, 40]
    for angle in angles:
        fill = transition_height(0.4, 0.08, angle) + 0.3
        overrides = common + ["mesh.size=0.04", "mesh.outlet_size=0.016",
                              f"mesh.half_angle_deg={angle}", f"mesh.fill_height={fill:.4f}",
                              f"mesh.bin_height={fill:.4f}", "output.xdmf_every=0",
                              "output.plots=false"]
        cfg = load_config("hopper", model=args.model, overrides=overrides)
        s = execute(cfg, os.path.join(outdir, f"theta_{angle:g}"), comm)
        r = s["results"]
        rows.append({"half_angle_deg": angle, "flow_pattern": r["flow_pattern"],
                     "moving_fraction": r["moving_fraction"],
                     "discharge_rate": r["discharge_rate"]})
        if comm.rank == 0:
            moving = (f"moving {r['moving_fraction']:.3f}" if r["flow_pattern"]
                      else f"({r['flow_pattern_note']})")
            print(f"θ_w = {angle:4.1f}°  {r['flow_pattern'] or '-':7s} {moving}  "
                  f"Q {r['discharge_rate']:.4g}", flush=True)
    transition = next((0.5 * (a["half_angle_deg"] + b["half_angle_deg"])
                       for a, b in zip(rows, rows[1:])
                       if a["flow_pattern"] == "mass" and b["flow_pattern"] == "funnel"), None)
    if comm.rank == 0:
        with open(os.path.join(outdir, "sweep.json"), "w") as fh:
            json.dump({"wall": args.wall, "model": args.model, "rows": rows,
                       "transition_half_angle_deg": transition}, fh, indent=2)
        print(f"mass → funnel transition near θ_w = {transition}°" if transition
              else "no transition in the sweep")
