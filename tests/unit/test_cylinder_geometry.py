"""The gmsh solid cylinder (and square prism) puts the lateral weak cube (or segment) where asked.
"""
import math

import numpy as np
import pytest

gmsh = pytest.importorskip("gmsh")

from geometries import cylinder as geo  # noqa: E402

DIAMETER, HEIGHT, SIDE = 1.0, 2.0, 0.15


def weak_zone(weak_zone_at, elevation, side=SIDE, cross_section="circle", facets=None,
              height=HEIGHT):
    """(bounding box (x0, y0, z0, x1, y1, z1), volume) of the specimen's weak zone (m, m³), and
    the area (m²) and bounding box of each facet group into ``facets``."""
    gmsh.initialize()
    try:
        gmsh.option.setNumber("General.Terminal", 0)
        gmsh.model.add("cylinder")
        geo.triaxial_cylinder(gmsh.model, diameter=DIAMETER, height=height, mesh_size=0.3,
                              weak_zone_size=side, weak_zone_at=weak_zone_at,
                              weak_zone_elevation=elevation, cross_section=cross_section)
        model, occ = gmsh.model, gmsh.model.occ
        tags = model.getEntitiesForPhysicalGroup(3, geo.WEAK_ZONE)
        # the prism's quarters cut the zone: in 2 (lateral) or 4 (the core on the axis) pieces
        pieces = 1 if cross_section == "circle" else (4 if weak_zone_at == "axis_bottom" else 2)
        assert len(tags) == pieces
        boxes = np.array([model.getBoundingBox(3, t) for t in tags])
        if facets is not None:
            for _, g in model.getPhysicalGroups(2):
                faces = model.getEntitiesForPhysicalGroup(2, g)
                facets[g] = (sum(occ.getMass(2, t) for t in faces),
                             [model.getBoundingBox(2, t) for t in faces])
        return ((*boxes[:, :3].min(axis=0), *boxes[:, 3:].max(axis=0)),
                sum(occ.getMass(3, t) for t in tags))
    finally:
        gmsh.finalize()


@pytest.mark.parametrize("elevation", [0.3, 0.7, 0.925])
def test_lateral_weak_cube_sits_at_its_elevation(elevation):
    (x0, y0, z0, x1, y1, z1), _ = weak_zone("lateral", elevation)
    tol = 1e-6
    assert z0 == pytest.approx(elevation * HEIGHT, abs=tol)
    assert z1 == pytest.approx(min(elevation * HEIGHT + SIDE, HEIGHT), abs=tol)
    assert x1 == pytest.approx(DIAMETER / 2, abs=tol)          # on the lateral surface
    assert x0 == pytest.approx(DIAMETER / 2 - SIDE, abs=tol)
    assert (y0, y1) == pytest.approx((-SIDE / 2, SIDE / 2), abs=tol)


@pytest.mark.parametrize("side", [0.15, 0.24])       # up to the largest allowed, D/4
def test_lateral_segment_spans_the_chord_at_its_depth(side):
    """The segment seed is the cylinder's part x > R − s, z ∈ [z0, z0 + s]: its y extent is the
    chord ±√(R² − (R − s)²), and its volume that of the circular segment times s."""
    (x0, y0, z0, x1, y1, z1), volume = weak_zone("lateral_segment", 0.0, side)
    R, tol = DIAMETER / 2, 1e-6
    half_chord = math.sqrt(R**2 - (R - side) ** 2)
    assert (z0, z1) == pytest.approx((0.0, side), abs=tol)
    assert (x0, x1) == pytest.approx((R - side, R), abs=tol)
    assert (y0, y1) == pytest.approx((-half_chord, half_chord), abs=1e-4)
    opening = 2 * math.acos((R - side) / R)               # the segment's central angle
    assert volume == pytest.approx(0.5 * R**2 * (opening - math.sin(opening)) * side, rel=1e-6)


@pytest.mark.parametrize("weak_zone_at", ["lateral", "lateral_segment"])
def test_square_prism_faces_and_weak_zone(weak_zone_at):
    """The prism of side D: platens of D², faces x = ±D/2 (LATERAL) and y = ±D/2 (LATERAL_Y) of
    2 D·H each; the cube is s³ at x > R − s, the segment the full width D along y."""
    faces = {}
    (x0, y0, z0, x1, y1, z1), volume = weak_zone(weak_zone_at, 0.3, cross_section="square",
                                                 facets=faces)
    R, tol = DIAMETER / 2, 1e-6
    assert (x0, x1) == pytest.approx((R - SIDE, R), abs=tol)
    assert (z0, z1) == pytest.approx((0.3 * HEIGHT, 0.3 * HEIGHT + SIDE), abs=tol)
    width = SIDE if weak_zone_at == "lateral" else DIAMETER
    assert (y0, y1) == pytest.approx((-width / 2, width / 2), abs=tol)
    assert volume == pytest.approx(SIDE * width * SIDE, rel=1e-9)
    area = {g: a for g, (a, _) in faces.items()}
    assert area[geo.BOTTOM] == pytest.approx(DIAMETER**2) == area[geo.TOP]
    assert area[geo.LATERAL] == pytest.approx(2 * DIAMETER * HEIGHT) == area[geo.LATERAL_Y]
    for marker, axis in ((geo.LATERAL, 0), (geo.LATERAL_Y, 1)):   # x faces, and y faces
        for box in faces[marker][1]:
            assert box[axis] == pytest.approx(box[axis + 3], abs=tol)
            assert abs(box[axis]) == pytest.approx(R, abs=tol)


@pytest.mark.parametrize("cross_section", ["circle", "square"])
@pytest.mark.parametrize("height", [HEIGHT, 0.3])      # 0.3: shorter than twice the core
def test_core_on_the_axis_is_the_weak_zone(cross_section, height):
    """The core at the bottom of the axis (diameter and height s) is the weak zone, and nothing
    else is, also in a specimen whose centre lies inside the core's height range."""
    side = 0.2
    (x0, y0, z0, x1, y1, z1), volume = weak_zone("axis_bottom", 0.0, side, cross_section,
                                                 height=height)
    assert (x0, y0, z0, x1, y1, z1) == pytest.approx((-0.1, -0.1, 0.0, 0.1, 0.1, side), abs=1e-6)
    assert volume == pytest.approx(math.pi * side**3 / 4, rel=1e-6)
