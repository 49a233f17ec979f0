# # How fast does a hopper discharge? Beverloo's law from the developed flow
#
# The steady discharge of a hopper (bin 0.4 m wide, walls at 20° to the
# vertical) is computed on a fixed mesh for five outlet widths D spanning ×3
# (problem `hopper_flow`: velocity and pressure, each model's flowing
# critical-state law).  Beverloo's law says the mass rate scales as
# Q ∝ ρ √g D^{3/2} in plane flow (D^{5/2} in a cone): the demo fits the
# exponent and compares C = Q/(ρ √g D^{3/2}) with continuum μ(I) results.
# `beverloo.json` lists the widths left out of the fit (`arrested_widths`: the
# material arches; `failed_widths`: no converged state) and the fitted ones
# whose continuation stalled (`not_steady_widths`, open symbols on the plot).
#
#     mpirun -n 2 .venv/bin/python demos/hopper_beverloo.py [--model M] [--conical] \
#         [--wall rough|smooth|frictional] [--short] [-o DIR]
#     mpirun -n 2 .venv/bin/python demos/hopper_beverloo.py --sweep-angle [--conical] \
#         [--phi-w DEG ...]
#
# `--sweep-angle` runs frictional hoppers over a range of half-angles for
# φ_w = 10° and 20° (conical; 10°, 20° and 30° plane) and finds where mass
# flow turns into funnel flow, against Jenike's conical boundary or, in plane
# flow, the values of his plane-flow chart for δ = 40° (reach δ ≈ 40° with
# `--set material.kappa0=0.8 --set material.kappa_star=0.643`).  Besides the
# sweep the demo writes the wall loads of the developed flow against those of
# the filled hopper (the "switch", from the Lagrangian `hopper` problem's
# filling stage).

# +
import argparse
import json
import math
import os
import shutil

import numpy as np
from mpi4py import MPI

from fenicsgran import plotting
from fenicsgran.analytic import (
    JENIKE_PLANE_CHART_DELTA_40,
    jenike_conical_half_angle,
    jenike_plane_half_angle,
)
from fenicsgran.config import has_config_key, load_config
from fenicsgran.schema import ConfigError, UnreadKeyError
from fenicsgran.logs import setup_logging
from fenicsgran.run import execute

parser = argparse.ArgumentParser(description="Beverloo scaling of the developed hopper flow")
parser.add_argument("-o", "--outdir", default=None)
parser.add_argument("--model", default="hencky_cone", choices=("hencky_cone", "nikolaevskii"))
parser.add_argument("--conical", action="store_true", help="axisymmetric conical hopper")
parser.add_argument("--wall", default="rough", choices=("rough", "smooth", "frictional"))
parser.add_argument("--short", action="store_true", help="three widths on a coarse mesh (CI)")
parser.add_argument("--sweep-angle", action="store_true", help="mass/funnel flow against Jenike")
parser.add_argument("--phi-w", dest="phi_w", type=float, action="append", default=None,
                    metavar="DEG", help="wall friction angle(s) of the sweep (default: 10 and 20 "
                    "conical, 10, 20 and 30 plane)")
parser.add_argument("--resume", action="store_true",
                    help="reuse the runs already in the output directory whose configuration is "
                    "the same (a sweep killed half-way goes on where it stopped)")
parser.add_argument("--set", dest="overrides", action="append", default=[], metavar="SEC.KEY=VALUE",
                    help="extra config override for every run (e.g. material.kappa_star=0.64)")
args = parser.parse_args()
comm = MPI.COMM_WORLD
geometry = "conical" if args.conical else "plane"
outdir = args.outdir or f"results/hopper_{'jenike' if args.sweep_angle else 'beverloo'}_{geometry}"
setup_logging(quiet=True, rank=comm.rank)
if comm.rank == 0:
    os.makedirs(outdir, exist_ok=True)


def finished(path, cfg):
    """The summary of a run already in ``path`` with the same configuration (``--resume``), or
    None.  A run that was interrupted (``signal``) or aborted (``error``) is not finished: it is
    run again.  Read on rank 0 and broadcast."""
    summary = None
    if comm.rank == 0 and args.resume:
        try:
            with open(os.path.join(path, "summary.json")) as fh:
                old = json.load(fh)
            # through JSON, so that tuples and lists compare equal
            ended = "signal" not in old and "error" not in old
            if ended and json.loads(json.dumps(cfg.as_dict())) == old.get("config"):
                summary = old
        except (OSError, ValueError):
            summary = None
    return comm.bcast(summary, root=0)


def user_overrides(problem, say=True):
    """``--set`` overrides for a run of ``problem``: the filling run (the Lagrangian ``hopper``)
    does not know the keys of the flow driver (e.g. ``loading.nonlocal_length``), and the flow
    driver does not read the solid's material keys (e.g. ``material.k``); those are left out
    of the run, and said so.  The kept ones are checked together, in :func:`flow`."""
    kept = []
    for item in args.overrides:
        if has_config_key(problem, args.model, item):
            try:
                load_config(problem, model=args.model,
                            overrides=[f"mesh.geometry={geometry}", *kept, item])
            except UnreadKeyError:
                if say and comm.rank == 0:
                    print(f"--set {item}: not read by {problem}, left out of its run", flush=True)
                continue
            except ConfigError:
                pass   # a bad value: the check in flow() reports it
            kept.append(item)
        elif say and comm.rank == 0:
            print(f"--set {item}: not a key of {problem}, left out of its run", flush=True)
    return kept


try:  # a bad --set is a usage error before any run, not a traceback in the middle of the sweep
    for item in args.overrides:   # a key of neither run is a typo, not a key to leave out
        if not any(has_config_key(p, args.model, item) for p in ("hopper_flow", "hopper")):
            load_config("hopper_flow", model=args.model, overrides=[item])   # its message
    for checked in ("hopper_flow", "hopper"):
        load_config(checked, model=args.model,
                    overrides=[f"mesh.geometry={geometry}", *user_overrides(checked, say=False)])
except ConfigError as err:
    parser.error(f"--set: {err}")


def flow(name, *overrides, problem="hopper_flow"):
    """One run into outdir/name; its summary."""
    cfg = load_config(problem, model=args.model,
                      overrides=[f"mesh.geometry={geometry}", *overrides,
                                 *user_overrides(problem)])
    path = os.path.join(outdir, name)
    summary = finished(path, cfg)
    if summary is not None:
        if comm.rank == 0:
            print(f"{name:>14s}: reused (--resume): {summary['stop_reason']}", flush=True)
        return summary
    summary = execute(cfg, path, comm)
    if comm.rank == 0:
        print(f"{name:>14s}: {summary['mesh']['dofs']} dofs, {summary['steps']} continuation "
              f"steps, {summary['newton_iterations']} Newton its, {summary['wall_time_s']:.1f} s: "
              f"{summary['stop_reason']}", flush=True)
    return summary
# -

# ## The outlet-width sweep
#
# Each width has an outlet mesh of D/16 (Q then converges to < 1 %).  The
# rate is kg/s per metre of the whole plane hopper (kg/s conical).

if not args.sweep_angle:
    widths = (0.05, 0.08, 0.12) if args.short else (0.04, 0.055, 0.075, 0.095, 0.12)
    size = 0.04 if args.short else 0.02
    runs = []
    for D in widths:
        s = flow(f"D_{D:g}", f"loading.wall={args.wall}", f"mesh.outlet_width={D}",
                 f"mesh.outlet_size={D / (8 if args.short else 16)}", f"mesh.size={size}")
        r = s["results"]
        runs.append({"D": D, "Q": r["discharge_rate"], "C": r["beverloo_coefficient"],
                     "steady": r["steady"], "arrested": r["discharge_arrested"],
                     "delta_deg": r["effective_friction_angle_deg"],
                     "dofs": s["mesh"]["dofs"], "newton_iterations": s["newton_iterations"],
                     "wall_time_s": s["wall_time_s"], "summary": s})
    expected = 2.5 if args.conical else 1.5
    # an arrested run (the material arches: Q ∝ δ, the creep of the regularization) has no
    # discharge rate to fit
    arched = [r["D"] for r in runs if r["arrested"]]
    # a run whose continuation never converged has no rate either (its results are null)
    failed = [r["D"] for r in runs if not r["arrested"] and r["Q"] is None]
    fitted = [r for r in runs if not r["arrested"] and r["Q"] is not None]
    D = np.array([r["D"] for r in fitted])
    Q = np.array([r["Q"] for r in fitted])
    # fitted, but said: a stalled continuation's rate is that of its last δ, not the steady one
    unsteady = [r["D"] for r in fitted if not r["steady"]]
    k, lnA = np.polyfit(np.log(D), np.log(Q), 1) if D.size >= 2 else (float("nan"),) * 2
    rho = runs[0]["summary"]["results"]["density"]
    g = runs[0]["summary"]["config"]["loading"]["gravity"]
    mu = runs[0]["summary"]["results"]["flowing_law"]["friction"]
    report = {"model": args.model, "geometry": geometry, "wall": args.wall, "friction": mu,
              "fitted_exponent": float(k), "beverloo_exponent": expected,
              "arrested_widths": arched, "failed_widths": failed, "not_steady_widths": unsteady,
              "coefficients": [r["C"] for r in runs],
              "runs": [{kk: vv for kk, vv in r.items() if kk != "summary"} for r in runs],
              "anchors": {"Staron-Lagree-Popinet 2012/2014, Dunatunga-Kamrin 2015 (mu(I), mu~0.38)":
                          [1.4, 1.55],
                          "Basilisk silo2DCo (mu_s = 0.1..0.5)": [1.95, 1.68, 1.43, 1.22, 1.08]}
              if not args.conical else {"Beverloo et al. 1961 (3D, glass and sand)": [0.58]}}
    if comm.rank == 0:
        print(f"\nfitted exponent of Q(D): {k:.3f} (Beverloo {expected}); C = "
              + ", ".join("—" if c is None else f"{c:.3f}" for c in report["coefficients"])
              + f"; friction μ = {mu:g}")
        if arched:
            print("no flow (the material arches; left out of the fit) at D = "
                  + ", ".join(f"{w:g}" for w in arched) + " m")
        if failed:
            print("no converged state (left out of the fit) at D = "
                  + ", ".join(f"{w:g}" for w in failed) + " m")
        if unsteady:
            print("not steady (the continuation stalled; fitted with the rate at its last δ, "
                  "open symbols on the plot) at D = " + ", ".join(f"{w:g}" for w in unsteady)
                  + " m")
        with open(os.path.join(outdir, "beverloo.json"), "w") as fh:
            json.dump(report, fh, indent=1)
        # the reference width's summary as the demo's own
        mid = runs[len(runs) // 2]["summary"]
        mid["results"]["beverloo_fit_exponent"] = float(k)
        with open(os.path.join(outdir, "summary.json"), "w") as fh:
            json.dump(mid, fh, indent=1)
        plt = plotting.pyplot()
        fig, ax = plt.subplots(figsize=(5.5, 4.2))
        scale = rho * math.sqrt(g)
        d = np.geomspace(min(widths) * 0.9, max(widths) * 1.1, 20)
        stalled = np.isin(D, unsteady)
        ax.loglog(D[~stalled], Q[~stalled], "o", color="C0",
                  label=f"{args.model}, {args.wall} walls (μ = {mu:g})")
        if stalled.any():
            ax.loglog(D[stalled], Q[stalled], "o", color="C0", mfc="none",
                      label="not steady (continuation stalled)")
        ax.loglog(d, np.exp(lnA) * d**k, "-", label=f"fit: exponent {k:.3f}")
        for i, w in enumerate(arched):
            ax.axvline(w, color="0.5", ls="--", lw=0.8, label="arches: no flow" if not i else None)
        for name, values in report["anchors"].items():
            for c in sorted({min(values), max(values)}):   # one line for a single value
                ax.loglog(d, c * scale * d**expected, ":", lw=1,
                          label=f"C = {c:g} ({name.split('(')[0].strip()})")
        ax.set_xlabel("outlet width D (m)")
        ax.set_ylabel("discharge rate Q (kg/s per m)" if not args.conical else "Q (kg/s)")
        ax.legend(fontsize=6)
        ax.grid(True, which="both", alpha=0.3)
        ax.set_title(f"Beverloo: Q ∝ D^{k:.2f} (expected {expected})")
        fig.tight_layout()
        fig.savefig(os.path.join(outdir, "beverloo.png"), dpi=120)
        plt.close(fig)
# -

# ## The switch: wall loads of the filled and of the discharging hopper
#
# The Lagrangian `hopper` problem fills the same hopper (D = 0.08 m) under
# gravity with the outlet closed; its wall stresses at the end of filling
# beside those of the developed flow show the peak that moves to the
# transition when the discharge starts.

if not args.sweep_angle and not args.short:
    wall = "frictional" if args.wall == "smooth" else args.wall
    developed = flow("switch_flow", f"loading.wall={wall}", "mesh.size=0.02",
                     "mesh.outlet_size=0.005")
    fill_height = 0.6 + 0.5 * (0.4 - 0.08) / math.tan(math.radians(20.0))
    filled = flow("switch_filling", f"loading.wall={wall}", f"mesh.fill_height={fill_height}",
                  "mesh.size=0.025", "mesh.outlet_size=0.01", "loading.opening_time=0.002",
                  "loading.discharge_max_time=0.004",
                  "output.xdmf_every=0", problem="hopper")
    if comm.rank == 0:
        ws_f = filled["results"]["wall_stresses_filled"]
        ws_d = developed["results"]["wall_stresses"]
        plt = plotting.pyplot()
        fig, ax = plt.subplots(figsize=(5.5, 4.5))
        ax.plot(np.array(ws_f["normal_stress"]) / 1e3, ws_f["y"], "s", ms=3,
                label="filled (hopper, Lagrangian)")
        for w, style in (("hopper", "-"), ("bin", "-")):
            ax.plot(np.array(ws_d[w]["normal_stress"]) / 1e3, ws_d[w]["y"], style, color="C1",
                    label="developed flow (hopper_flow)" if w == "hopper" else None)
        ax.axhline(0.5 * (0.4 - 0.08) / math.tan(math.radians(20.0)), color="0.6", lw=0.8)
        ax.set_xlabel("wall normal stress (kPa, compression +)")
        ax.set_ylabel("height above the outlet (m)")
        ax.set_title(f"the switch ({wall} walls)")
        ax.legend(fontsize=8)
        ax.grid(True, alpha=0.3)
        fig.tight_layout()
        fig.savefig(os.path.join(outdir, "switch.png"), dpi=120)
        plt.close(fig)

# ## Mass or funnel flow: the half-angle sweep
#
# Frictional walls; a hopper flows as funnel flow when the converging wall is
# stagnant (slower than 1 % of the mean speed through its horizontal cross-section) over
# at least 5 % of its length.  Jenike's conical boundary θc(δ, φ_w) uses the δ measured in the
# computed flow; his plane-flow chart is compared only where that δ is 40° ± 2°.

if args.sweep_angle:
    if args.conical:
        angles = {10.0: (35, 45, 55, 60, 65, 70, 75, 80), 20.0: (15, 20, 25, 30, 35, 40, 50, 60)}
    else:
        angles = {10.0: (35, 45, 55, 65, 70, 75), 20.0: (30, 40, 50, 55, 60, 65, 70),
                  30.0: (10, 20, 25, 30, 35, 40, 45, 50)}
    if args.short:
        angles = {20.0: (15, 35)}
    if args.phi_w:
        unknown = sorted(set(args.phi_w) - set(angles))
        if unknown:
            parser.error(f"--phi-w {unknown}: the sweep has angles for φ_w in {sorted(angles)}")
        angles = {w: angles[w] for w in args.phi_w}
    sweep = {}
    for phi_w, ths in angles.items():
        rows = []
        for th in ths:
            s = flow(f"phiw{phi_w:g}_th{th}", "loading.wall=frictional",
                     f"loading.wall_friction_deg={phi_w}", f"mesh.half_angle_deg={th}",
                     "mesh.size=0.04" if args.short else "mesh.size=0.025",
                     "mesh.outlet_size=0.01" if args.short else "mesh.outlet_size=0.005")
            r = s["results"]
            rows.append({"half_angle_deg": th, "flow_pattern": r["flow_pattern"],
                         "hopper_wall_dead_fraction": r["hopper_wall_dead_fraction"],
                         "dead_zone_fraction": r["dead_zone_fraction"], "steady": r["steady"],
                         "delta_deg": r["effective_friction_angle_deg"]})
            last = s
        # only steady runs are classified (a stalled continuation's state is not the flow)
        steady = [row for row in rows if row["steady"]]
        deltas = [row["delta_deg"] for row in steady if row["delta_deg"]]
        delta = float(np.median(deltas)) if deltas else None   # null in jenike.json, not NaN
        funnel = [row["half_angle_deg"] for row in steady if row["flow_pattern"] == "funnel"]
        mass = [row["half_angle_deg"] for row in steady if row["flow_pattern"] == "mass"
                and (not funnel or row["half_angle_deg"] < min(funnel))]
        transition = 0.5 * (max(mass) + min(funnel)) if mass and funnel else None
        jenike = (None if delta is None
                  else jenike_conical_half_angle(delta, phi_w) if args.conical
                  else jenike_plane_half_angle(delta, phi_w))
        sweep[phi_w] = {"rows": rows, "delta_deg": delta, "transition_deg": transition,
                        "all_mass_up_to_deg": max(mass) if mass and not funnel else None,
                        "not_steady_deg": [row["half_angle_deg"] for row in rows
                                           if not row["steady"]],
                        "jenike_deg": jenike,
                        "jenike_source": "conical closed form" if args.conical else
                        "plane-flow chart, delta = 40 deg (Jenike 1964)"}
    if comm.rank == 0:
        for phi_w, res in sweep.items():
            found = (f"mass → funnel at θ_w ≈ {res['transition_deg']}°" if res["transition_deg"]
                     else f"mass flow at every steady angle up to {res['all_mass_up_to_deg']}°"
                     if res["all_mass_up_to_deg"] else "no mass flow in the sweep")
            if res["not_steady_deg"]:
                found += f"; not steady (left out) at {res['not_steady_deg']}°"
            ref = (f"{res['jenike_deg']:.1f}°" if res["jenike_deg"] is not None
                   else "no value for this δ")
            measured = (f"δ = {res['delta_deg']:.1f}° measured" if res["delta_deg"] is not None
                        else "no steady run to measure δ")
            print(f"φ_w = {phi_w:g}°: {found} (Jenike, {res['jenike_source']}: {ref}; "
                  f"{measured})")
        with open(os.path.join(outdir, "jenike.json"), "w") as fh:
            json.dump({str(k): v for k, v in sweep.items()}, fh, indent=1)
        with open(os.path.join(outdir, "summary.json"), "w") as fh:
            json.dump(last, fh, indent=1)
        plt = plotting.pyplot()
        fig, ax = plt.subplots(figsize=(5.5, 4.2))
        d = float(np.nanmedian([res["delta_deg"] if res["delta_deg"] is not None else np.nan
                                for res in sweep.values()]))
        if args.conical:
            pw = np.linspace(0.0, 0.99 * d, 60)
            ax.plot(pw, [jenike_conical_half_angle(d, w) for w in pw], "-",
                    label=f"Jenike conical, δ = {d:.1f}°")
        elif jenike_plane_half_angle(d, 20.0) is not None:
            pw = sorted(JENIKE_PLANE_CHART_DELTA_40)
            ax.plot(pw, [JENIKE_PLANE_CHART_DELTA_40[w] for w in pw], "s--",
                    label="Jenike plane-flow chart, δ = 40°")
        marks = {"mass": ("o", "C2"), "funnel": ("x", "C3"), "not steady": ("^", "0.6")}
        for phi_w, res in sweep.items():
            for row in res["rows"]:
                m, c = marks[row["flow_pattern"] if row["steady"] else "not steady"]
                ax.plot(phi_w, row["half_angle_deg"], m, color=c, mfc="none" if m == "^" else c)
        for name, (m, c) in marks.items():
            ax.plot([], [], m, color=c, mfc="none" if m == "^" else c,
                    label=f"{name} (computed)" if name != "not steady" else "not steady")
        ax.set_xlabel("wall friction angle φ_w (deg)")
        ax.set_ylabel("hopper half-angle θ_w (deg)")
        ax.legend(fontsize=8)
        ax.grid(True, alpha=0.3)
        fig.tight_layout()
        fig.savefig(os.path.join(outdir, "jenike.png"), dpi=120)
        plt.close(fig)

if comm.rank == 0 and args.short:   # CI: keep only what the test reads
    for entry in os.listdir(outdir):
        if os.path.isdir(os.path.join(outdir, entry)):
            shutil.rmtree(os.path.join(outdir, entry), ignore_errors=True)
