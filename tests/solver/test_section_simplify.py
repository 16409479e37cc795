"""Section polygon simplification for meshing (fe.solid_mesh.simplify_polygon, models.solid_rig.rig_section_polygon)."""

from __future__ import annotations

import numpy as np
import pytest

from railcorr.fe.sections import polygon_properties
from railcorr.fe.solid_mesh import centre_and_bottom_vertices, polygon_moments, polygon_quads, simplify_polygon
from railcorr.models.solid_chain import section_polygon
from railcorr.models.solid_rig import RIG_ROW_Y_M, SECTION_MOMENT_RTOL, SECTION_SIMPLIFY_FRACTION, rig_section_polygon

EDGE_M = 0.004  # the rig's default quad edge


def _boundary_distance(points, polygon) -> np.ndarray:
    """Distance (m) of each point to the nearest edge of the closed polygon."""
    a, b = polygon, np.roll(polygon, -1, axis=0)
    d = b - a
    t = np.clip(np.einsum("pek,ek->pe", points[:, None, :] - a[None], d) / np.einsum("ek,ek->e", d, d), 0.0, 1.0)
    foot = a[None] + t[..., None] * d[None]
    return np.linalg.norm(points[:, None, :] - foot, axis=2).min(axis=1)


def _has(polygon, point) -> bool:
    return bool(np.any(np.all(np.abs(polygon - point) < 1e-12, axis=1)))


def test_polygon_moments_of_a_rectangle():
    b, h = 0.03, 0.05
    m = polygon_moments([[0.01, 0.02], [0.01 + b, 0.02], [0.01 + b, 0.02 + h], [0.01, 0.02 + h]])
    np.testing.assert_allclose(m, [b * h, b * h**3 / 12, h * b**3 / 12], rtol=1e-12)


def test_collinear_vertices_go_and_kept_ones_stay():
    # A unit square with extra vertices on its edges and a 1e-4 bump: only the corners matter.
    square = np.array([[0, 0], [0.5, 0], [1, 0], [1, 0.3], [1, 1], [0.5, 1 + 1e-4], [0, 1], [0, 0.5]], float)
    out = simplify_polygon(square, 1e-3, moment_rtol=1e-3)
    np.testing.assert_array_equal(out, square[[0, 2, 4, 6]])
    kept = simplify_polygon(square, 1e-3, keep=[1, 7], moment_rtol=1e-3)
    np.testing.assert_array_equal(kept, square[[0, 1, 2, 4, 6, 7]])
    # A vertex farther out than the tolerance stays.
    assert len(simplify_polygon(square, 5e-5, moment_rtol=1e-3)) == 5


@pytest.mark.parametrize("half", [False, True])
def test_rig_polygon_keeps_mesh_vertices_outline_and_moments(half):
    original = section_polygon("rig_rail", half, RIG_ROW_Y_M)
    simple = rig_section_polygon(half, EDGE_M)
    assert len(simple) <= len(original) - 4  # the head's 0.4 mm chord and the web fillets' middle vertices at least
    # Every foot-bottom vertex (row vertices, foot corners) and every centre-line vertex (crown, symmetry ends) stays.
    for p in original[centre_and_bottom_vertices(original)]:
        assert _has(simple, p)
    for y in RIG_ROW_Y_M[RIG_ROW_Y_M > 0] if half else RIG_ROW_Y_M:
        assert _has(simple, [y, 0.0])
    assert _has(simple, [0.0, original[:, 1].max()])
    # The outline moves by at most the tolerance.
    assert _boundary_distance(original, simple).max() <= SECTION_SIMPLIFY_FRACTION * EDGE_M + 1e-12
    # Area and second moments from sectionproperties (independent of polygon_moments) within the tolerance.
    a = polygon_properties(original, warping=False)
    b = polygon_properties(simple, warping=False)
    for name in ("area_m2", "second_moment_y_m4", "second_moment_z_m4"):
        assert abs(getattr(b, name) / getattr(a, name) - 1.0) <= SECTION_MOMENT_RTOL, name
    if not half:
        # The full section stays symmetric about y = 0.
        mirrored = simple * [-1.0, 1.0]
        assert all(_has(simple, p) for p in mirrored)


def test_simplified_rig_polygon_meshes_with_fewer_nodes():
    # At a 5 mm edge the profile's 0.4-1.3 mm chords fix the spacing (297 nodes); the simplified polygon gives 125.
    original = polygon_quads(section_polygon("rig_rail", False, RIG_ROW_Y_M), 0.005)
    simple = polygon_quads(rig_section_polygon(False, 0.005), 0.005)
    assert len(simple.nodes_yz_m) < 0.5 * len(original.nodes_yz_m)
    # Same material: the meshed area (sum of quad areas) is the polygon's, within the moment tolerance.
    def area(sec):
        q = sec.nodes_yz_m[sec.quads]
        return 0.5 * np.sum(q[:, :, 0] * np.roll(q[:, :, 1], -1, 1) - np.roll(q[:, :, 0], -1, 1) * q[:, :, 1])

    assert abs(area(simple) / area(original) - 1.0) <= SECTION_MOMENT_RTOL
