"""Hopper (silo) fill: a vertical-walled bin over a converging section ending in an outlet.

One builder serves both hoppers the problem knows: the half section x ≥ 0 of
a plane-flow wedge hopper (mirror symmetry about x = 0) and the meridian
r ≥ 0 of an axisymmetric conical hopper (the same polygon, revolved about
the axis x = 0 by the solver's axisymmetric formulation).  Lengths in m;
the outlet is at y = 0, the axis/centre line at x = 0.

    (0, H_f) ──────── top ──────── (B/2, H_f)
       │                               │ bin wall (x = B/2)
      axis                          (B/2, y_t)   y_t = (B − D)/(2 tan θ_w)
       │                            ╱ hopper wall (half-angle θ_w to the vertical)
    (0, 0) ── outlet ── (D/2, 0) ╱

The material domain is the fill (up to the fill height H_f, flat free
surface); the bin height only bounds H_f.  If H_f ≤ y_t the fill ends inside
the converging section (no bin wall).  Physical groups (constants below):
cells FILL; facets OUTLET, HOPPER_WALL, BIN_WALL, TOP (the free surface) and
AXIS.  Element size ``mesh_size``, refined to ``outlet_size`` at the outlet
(gmsh Distance + Threshold fields, growing over two bin half-widths).
"""
from __future__ import annotations

import math

FILL = 1
OUTLET, HOPPER_WALL, BIN_WALL, TOP, AXIS = 1, 2, 3, 4, 5
NAMES = {OUTLET: "outlet", HOPPER_WALL: "hopper_wall", BIN_WALL: "bin_wall", TOP: "top",
         AXIS: "axis"}


def transition_height(bin_width: float, outlet_width: float, half_angle_deg: float) -> float:
    """Height y_t of the top of the converging section above the outlet, m."""
    return 0.5 * (bin_width - outlet_width) / math.tan(math.radians(half_angle_deg))


def outline(bin_width: float, outlet_width: float, half_angle_deg: float, fill_height: float):
    """Corner points of the fill polygon, counter-clockwise from the outlet centre, and the
    facet group of each edge (edge i joins point i and i + 1)."""
    yt = transition_height(bin_width, outlet_width, half_angle_deg)
    b, d = 0.5 * bin_width, 0.5 * outlet_width
    if fill_height > yt:
        pts = [(0.0, 0.0), (d, 0.0), (b, yt), (b, fill_height), (0.0, fill_height)]
        groups = [OUTLET, HOPPER_WALL, BIN_WALL, TOP, AXIS]
    else:
        x_top = d + fill_height * math.tan(math.radians(half_angle_deg))
        pts = [(0.0, 0.0), (d, 0.0), (x_top, fill_height), (0.0, fill_height)]
        groups = [OUTLET, HOPPER_WALL, TOP, AXIS]
    return pts, groups


def _set_field_option(setter, tag, names, value):
    """Set a mesh-field option under the first of its names gmsh knows (they changed in 4.x)."""
    for name in names:
        try:
            setter(tag, name, value)
            return
        except Exception:   # gmsh raises a bare Exception for an unknown option
            continue
    raise RuntimeError(f"gmsh knows none of the field options {names}")


def hopper_fill(model, bin_width: float = 0.4, outlet_width: float = 0.08,
                half_angle_deg: float = 20.0, fill_height: float = 0.8, mesh_size: float = 0.02,
                outlet_size: float = 0.008, order: int = 1):
    """Add the fill polygon to ``model`` with its physical groups and mesh it (triangles)."""
    import gmsh

    pts, groups = outline(bin_width, outlet_width, half_angle_deg, fill_height)
    geo = model.geo
    ptags = [geo.addPoint(x, y, 0.0) for x, y in pts]
    ltags = [geo.addLine(ptags[i], ptags[(i + 1) % len(ptags)]) for i in range(len(ptags))]
    loop = geo.addCurveLoop(ltags)
    surface = geo.addPlaneSurface([loop])
    geo.synchronize()
    model.addPhysicalGroup(2, [surface], FILL)
    model.setPhysicalName(2, FILL, "fill")
    for group in sorted(set(groups)):
        lines = [lt for lt, g in zip(ltags, groups) if g == group]
        model.addPhysicalGroup(1, lines, group)
        model.setPhysicalName(1, group, NAMES[group])
    # refinement toward the outlet
    field = model.mesh.field
    dist = field.add("Distance")
    _set_field_option(field.setNumbers, dist, ("CurvesList", "EdgesList"),
                      [ltags[groups.index(OUTLET)]])
    _set_field_option(field.setNumber, dist, ("Sampling", "NumPointsPerCurve", "NNodesByEdge"), 50)
    thr = field.add("Threshold")
    field.setNumber(thr, "InField", dist)
    field.setNumber(thr, "SizeMin", min(outlet_size, mesh_size))
    field.setNumber(thr, "SizeMax", mesh_size)
    field.setNumber(thr, "DistMin", 0.5 * outlet_width)
    field.setNumber(thr, "DistMax", 0.5 * outlet_width + bin_width)
    field.setAsBackgroundMesh(thr)
    gmsh.option.setNumber("Mesh.MeshSizeExtendFromBoundary", 0)
    gmsh.option.setNumber("Mesh.MeshSizeFromPoints", 0)
    gmsh.option.setNumber("Mesh.MeshSizeFromCurvature", 0)
    gmsh.option.setNumber("Mesh.Algorithm", 6)
    model.mesh.generate(2)
    model.mesh.setOrder(order)
    return model
