"""Plane-strain biaxial specimen: a rectangle with a small weak square in one corner.

Physical groups (named constants below): cells SPECIMEN and WEAK_ZONE; facets
BOTTOM (y = 0), TOP (y = height), LEFT (x = 0), RIGHT (x = width).  Lengths in m.
The mesh is unstructured (Frontal-Delaunay triangles) with a uniform target size,
so no mesh direction favours a band angle.
"""
from __future__ import annotations

SPECIMEN, WEAK_ZONE = 1, 2
BOTTOM, TOP, LEFT, RIGHT = 1, 2, 3, 4


def biaxial_specimen(model, width: float = 1.0, height: float = 2.0, mesh_size: float = 0.04,
                     weak_zone_size: float = 0.1, order: int = 1, weak_zone_origin=(0.0, 0.0)):
    """Add the specimen to ``model`` and mesh it; the weak square's lower-left corner
    is ``weak_zone_origin`` (default the corner (0, 0))."""
    wx, wy = weak_zone_origin
    occ = model.occ
    body = occ.addRectangle(0.0, 0.0, 0.0, width, height)
    if weak_zone_size > 0.0:
        weak = occ.addRectangle(wx, wy, 0.0, weak_zone_size, weak_zone_size)
        occ.fragment([(2, body)], [(2, weak)])
    occ.synchronize()
    eps = 1e-8 * max(width, height)
    weak_surfaces, body_surfaces = [], []
    for dim, tag in model.getEntities(2):
        cx, cy, _ = model.occ.getCenterOfMass(dim, tag)
        small = (weak_zone_size > 0.0 and wx < cx < wx + weak_zone_size
                 and wy < cy < wy + weak_zone_size)
        (weak_surfaces if small else body_surfaces).append(tag)
    model.addPhysicalGroup(2, body_surfaces, SPECIMEN)
    model.setPhysicalName(2, SPECIMEN, "specimen")
    if weak_surfaces:
        model.addPhysicalGroup(2, weak_surfaces, WEAK_ZONE)
        model.setPhysicalName(2, WEAK_ZONE, "weak_zone")
    sides = {BOTTOM: [], TOP: [], LEFT: [], RIGHT: []}
    for dim, tag in model.getEntities(1):
        cx, cy, _ = model.occ.getCenterOfMass(dim, tag)
        if abs(cy) < eps:
            sides[BOTTOM].append(tag)
        elif abs(cy - height) < eps:
            sides[TOP].append(tag)
        elif abs(cx) < eps:
            sides[LEFT].append(tag)
        elif abs(cx - width) < eps:
            sides[RIGHT].append(tag)
    for marker, name in ((BOTTOM, "bottom"), (TOP, "top"), (LEFT, "left"), (RIGHT, "right")):
        model.addPhysicalGroup(1, sides[marker], marker)
        model.setPhysicalName(1, marker, name)
    import gmsh
    gmsh.option.setNumber("Mesh.CharacteristicLengthMin", mesh_size)
    gmsh.option.setNumber("Mesh.CharacteristicLengthMax", mesh_size)
    gmsh.option.setNumber("Mesh.Algorithm", 6)
    model.mesh.generate(2)
    model.mesh.setOrder(order)
    return model
