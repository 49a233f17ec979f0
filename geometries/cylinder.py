"""Solid specimen for 3D triaxial tests, axis along z, base at z = 0: a cylinder or a square prism.

Physical groups: cells SPECIMEN, WEAK_ZONE (a small coaxial cylinder at the
bottom of the axis, diameter and height ``weak_zone_size``, or a lateral zone); facets BOTTOM
(z = 0), TOP (z = height), LATERAL (r = diameter/2; of the prism, the faces x = ±W/2) and, of the
prism only, LATERAL_Y (the faces y = ±W/2).  The bottom centre and (diameter/2, 0, 0) are mesh
vertices.  Lengths in m.
"""
from __future__ import annotations

import math

SPECIMEN, WEAK_ZONE = 1, 2
BOTTOM, TOP, LATERAL, LATERAL_Y = 1, 2, 5, 6


def triaxial_cylinder(model, diameter: float = 1.0, height: float = 2.0, mesh_size: float = 0.1,
                      weak_zone_size: float = 0.0, weak_zone_at: str = "axis_bottom",
                      weak_zone_elevation: float = 0.7, cross_section: str = "circle"):
    """Add the cylinder (and the weak zone) to ``model`` and mesh it with tetrahedra.

    ``cross_section``: "circle" (diameter ``diameter``) or "square" (side ``diameter``, faces
    normal to x and y, built from four quarter prisms so that the axis and the mid-lines of the
    faces are mesh edges).

    ``weak_zone_at``: "axis_bottom", a coaxial core at the base (seeds a cone), or
    "lateral", a cube of side ``weak_zone_size`` at the surface on the x axis, its lower face
    at ``weak_zone_elevation`` × height (a local, non-axisymmetric seed), or
    "lateral_segment", the part of the cylinder with x > R − ``weak_zone_size`` in a layer of that
    thickness from the same height: a seed along a chord of the section, whose strike is the
    y axis."""
    import gmsh
    occ = model.occ
    R = diameter / 2
    square = cross_section == "square"

    def section():
        """The specimen's volumes: the cylinder, or the prism's four quarters."""
        if square:
            return [(3, occ.addBox(x0, y0, 0.0, R, R, height)) for x0 in (-R, 0.0)
                    for y0 in (-R, 0.0)]
        return [(3, occ.addCylinder(0.0, 0.0, 0.0, 0.0, 0.0, height, R))]

    body = section()
    if square:
        occ.fragment(body, [])
        body = occ.getEntities(3)
    zone = _weak_zone_box(R, height, weak_zone_size, weak_zone_at, weak_zone_elevation * height)
    if weak_zone_size > 0.0:
        if weak_zone_at in ("lateral", "lateral_segment"):   # a cube, or the whole chord along y
            x0, y0, z0, x1, y1, z1 = zone
            core = occ.addBox(x0, y0, z0, x1 - x0, y1 - y0, z1 - z0)
            if not square:   # the box is inside the prism's section already
                occ.intersect([(3, core)], section(), tag=-1, removeObject=True, removeTool=True)
                core = occ.getEntities(3)[-1][1]
        else:
            core = occ.addCylinder(0.0, 0.0, 0.0, 0.0, 0.0, weak_zone_size, weak_zone_size / 2)
        occ.fragment(body, [(3, core)])
    occ.synchronize()
    eps = 1e-6 * max(diameter, height)
    weak = [tag for _, tag in model.getEntities(3)
            if _inside(model.getBoundingBox(3, tag), zone, eps)] if weak_zone_size > 0.0 else []
    solid = [tag for _, tag in model.getEntities(3) if tag not in weak]
    model.addPhysicalGroup(3, solid, SPECIMEN)
    model.setPhysicalName(3, SPECIMEN, "specimen")
    if weak:
        model.addPhysicalGroup(3, weak, WEAK_ZONE)
        model.setPhysicalName(3, WEAK_ZONE, "weak_zone")
    sides = {BOTTOM: [], TOP: [], LATERAL: [], LATERAL_Y: []}
    for dim, tag in model.getEntities(2):
        x0, y0, z0, x1, y1, z1 = model.getBoundingBox(dim, tag)
        cx, cy, cz = occ.getCenterOfMass(dim, tag)
        if abs(z1 - z0) < 1e-3 * height and abs(cz) < eps:
            sides[BOTTOM].append(tag)
        elif abs(z1 - z0) < 1e-3 * height and abs(cz - height) < eps:
            sides[TOP].append(tag)
        elif square and abs(y1 - y0) < eps and abs(abs(cy) - R) < eps:
            sides[LATERAL_Y].append(tag)
        elif square and abs(x1 - x0) < eps and abs(abs(cx) - R) < eps:
            sides[LATERAL].append(tag)
        elif (not square and max(abs(x0), abs(x1), abs(y0), abs(y1)) > R - 1e-3 * R
              and abs(z1 - z0) > 1e-3 * height):
            sides[LATERAL].append(tag)
    names = ((BOTTOM, "bottom"), (TOP, "top"), (LATERAL, "lateral"))
    for marker, name in names + (((LATERAL_Y, "lateral_y"),) if square else ()):
        model.addPhysicalGroup(2, sides[marker], marker)
        model.setPhysicalName(2, marker, name)
    if not square:   # the prism's quarters meet at the bottom centre: a vertex already
        # a mesh vertex at the bottom centre, where the smooth-platen conditions hold u_x = u_y = 0
        # (without it x-translation is a zero-energy mode: the stiffness is singular)
        centre = occ.addPoint(0.0, 0.0, 0.0)
        occ.synchronize()
        disk = min(sides[BOTTOM], key=lambda tag: math.dist(
            model.getClosestPoint(2, tag, [0.0, 0.0, 0.0])[0], (0.0, 0.0, 0.0)))
        model.mesh.embed(0, [centre], 2, disk)
    gmsh.option.setNumber("Mesh.CharacteristicLengthMin", mesh_size)
    gmsh.option.setNumber("Mesh.CharacteristicLengthMax", mesh_size)
    model.mesh.generate(3)
    return model


def _weak_zone_box(R, height, side, weak_zone_at, z0):
    """(x0, y0, z0, x1, y1, z1) of the box the weak zone fills or fits in (m): the lateral cube
    or segment (the box the cylinder clips; the prism's segment spans y ∈ [−R, R]), or the core
    at the bottom of the axis."""
    if weak_zone_at in ("lateral", "lateral_segment"):
        w = side / 2 if weak_zone_at == "lateral" else R
        return (R - side, -w, z0, R, w, min(z0 + side, height))
    return (-side / 2, -side / 2, 0.0, side / 2, side / 2, side)


def _inside(box, zone, tol):
    """Whether the bounding box ``box`` lies in ``zone`` (both (x0, y0, z0, x1, y1, z1), m)."""
    return all(box[i] >= zone[i] - tol and box[i + 3] <= zone[i + 3] + tol for i in range(3))
