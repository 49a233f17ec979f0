"""The gmsh solid cylinder puts the lateral weak cube (or segment) where asked."""
import math

import pytest

gmsh = pytest.importorskip("gmsh")

from geometries import cylinder as geo  # noqa: E402


@pytest.mark.parametrize("elevation", [0.3, 0.7, 0.925])
def test_lateral_weak_cube_sits_at_its_elevation(elevation):
    diameter, height, side = 1.0, 2.0, 0.15
    gmsh.initialize()
    try:
        gmsh.option.setNumber("General.Terminal", 0)
        gmsh.model.add("cylinder")
        geo.triaxial_cylinder(gmsh.model, diameter=diameter, height=height, mesh_size=0.3,
                              weak_zone_size=side, weak_zone_at="lateral",
                              weak_zone_elevation=elevation)
        tags = gmsh.model.getEntitiesForPhysicalGroup(3, geo.WEAK_ZONE)
        assert len(tags) == 1
        x0, y0, z0, x1, y1, z1 = gmsh.model.getBoundingBox(3, tags[0])
    finally:
        gmsh.finalize()
    tol = 1e-6
    assert z0 == pytest.approx(elevation * height, abs=tol)
    assert z1 == pytest.approx(min(elevation * height + side, height), abs=tol)
    assert x1 == pytest.approx(diameter / 2, abs=tol)          # on the lateral surface
    assert x0 == pytest.approx(diameter / 2 - side, abs=tol)
    assert (y0, y1) == pytest.approx((-side / 2, side / 2), abs=tol)


def test_lateral_segment_spans_the_chord_at_its_depth():
    """The segment seed is the cylinder's part x > R − s, z ∈ [z0, z0 + s]: its y extent is the
    chord ±√(R² − (R − s)²), and its volume that of the circular segment times s."""
    diameter, height, side, elevation = 1.0, 2.0, 0.15, 0.0
    R = diameter / 2
    gmsh.initialize()
    try:
        gmsh.option.setNumber("General.Terminal", 0)
        gmsh.model.add("cylinder")
        geo.triaxial_cylinder(gmsh.model, diameter=diameter, height=height, mesh_size=0.3,
                              weak_zone_size=side, weak_zone_at="lateral_segment",
                              weak_zone_elevation=elevation)
        tags = gmsh.model.getEntitiesForPhysicalGroup(3, geo.WEAK_ZONE)
        assert len(tags) == 1
        x0, y0, z0, x1, y1, z1 = gmsh.model.getBoundingBox(3, tags[0])
        volume = gmsh.model.occ.getMass(3, tags[0])
    finally:
        gmsh.finalize()
    tol = 1e-6
    half_chord = math.sqrt(R**2 - (R - side) ** 2)
    assert (z0, z1) == pytest.approx((0.0, side), abs=tol)
    assert (x0, x1) == pytest.approx((R - side, R), abs=tol)
    assert (y0, y1) == pytest.approx((-half_chord, half_chord), abs=1e-4)
    opening = 2 * math.acos((R - side) / R)               # the segment's central angle
    assert volume == pytest.approx(0.5 * R**2 * (opening - math.sin(opening)) * side, rel=1e-6)
