"""Solid 54E1 rail: gmsh section mesh, extrusion, and the rail-seat column model.

References: the polygon's own area (shoelace formula), the bar's exact
uniform-stress solution u = F x / (E A), and mesh refinement.
"""

from __future__ import annotations

import numpy as np
import pytest

from railcorr.fe.hex8 import hex8_volume
from railcorr.fe.sections import load_profile
from railcorr.fe.solid_mesh import extrude, polygon_quads
from railcorr.models.rail_seat import rigid_column_stiffness, section_node_weights

COARSE = dict(section_edge_m=8e-3, fine_dx_m=10e-3, coarse_dx_m=40e-3, length_m=0.6)


def _shoelace(points):
    p = np.asarray(points)
    return 0.5 * abs(np.sum(p[:, 0] * np.roll(p[:, 1], -1) - np.roll(p[:, 0], -1) * p[:, 1]))


def test_54e1_quad_mesh_and_extrusion_keep_the_polygon_area():
    pts = load_profile("54E1")["points_yz_m"]
    section = polygon_quads(pts, 4e-3)
    weights = section_node_weights(section)
    # Straight-edged polygon meshed by straight-edged quads: the area is
    # exact up to gmsh's boundary nodes lying on the polygon (round-off).
    assert weights.sum() == pytest.approx(_shoelace(pts), rel=1e-9)
    mesh = extrude(section, np.linspace(0.0, 0.1, 6))
    assert hex8_volume(mesh.nodes_xyz_m[mesh.hexes]).sum() == pytest.approx(0.1 * _shoelace(pts), rel=1e-9)
    # Node sets: the foot-bottom nodes span the polygon's flat bottom exactly.
    zb = mesh.nodes_xyz_m[mesh.node_sets["foot_bottom"], 2]
    p = np.asarray(pts)
    flat = p[np.abs(p[:, 1] - p[:, 1].min()) < 1e-9, 0]
    assert np.all(np.abs(zb - p[:, 1].min()) < 1e-9)
    yb = mesh.nodes_xyz_m[mesh.node_sets["foot_bottom_layer_0"], 1]
    assert yb.max() - yb.min() == pytest.approx(flat.max() - flat.min(), abs=1e-9)
    assert len(mesh.node_sets["end_max_x"]) == len(section.nodes_yz_m)


def test_plane_section_constraint_reproduces_the_beam_exactly():
    # nu = 0 and the whole section fixed at the column: the uniform stress
    # field u = +-F (x - x0) / (E A) is exact in the solid (patch test), so
    # the solid's end displacement equals the beam's to round-off / CG
    # tolerance (1e-10 relative residual).
    r = rigid_column_stiffness(poisson_ratio=0.0, fix_whole_section=True, **COARSE)
    assert r.end_displacement_m == pytest.approx(r.beam_end_displacement_m, rel=1e-7)


def test_one_foot_column_is_a_finite_stiffness_converging_with_the_mesh():
    coarse = rigid_column_stiffness(**COARSE)
    finer = rigid_column_stiffness(section_edge_m=8e-3, fine_dx_m=5e-3, coarse_dx_m=20e-3, length_m=0.6)
    # The column is far from rigid: the foot and web add compliance, the
    # ends move more than the beam predicts.
    assert coarse.end_displacement_m > 1.5 * coarse.beam_end_displacement_m
    assert 0 < coarse.column_stiffness_n_per_m < np.inf
    # A line support in 3D softens like log(1/h) under refinement, slowly:
    # halving dx (the direction that matters for a line support) changes k by a few % -> 10 %.
    assert finer.column_stiffness_n_per_m == pytest.approx(coarse.column_stiffness_n_per_m, rel=0.10)
    assert finer.column_stiffness_n_per_m < coarse.column_stiffness_n_per_m  # refinement only softens


def test_track_stations_are_equally_spaced_through_columns_and_cuts():
    """The solid track's stations: one spacing everywhere, at most the asked one, through every column and cut."""
    from railcorr.models.solid_chain import section_mesh, uniform_spacing
    from railcorr.models.solid_track import COLUMN_SPACING_M, ROW_Y_M, build_piece, station_spacing_m
    from railcorr.schema import TrackModel

    # 70 mm and 230 mm have the divisors 10, 5, 10/3, 2.5, 2 mm ...
    assert uniform_spacing([0.07, 0.23], 0.01) == pytest.approx(0.01)
    assert uniform_spacing([0.07, 0.23], 0.0075) == pytest.approx(0.005)
    assert uniform_spacing([0.07, 0.23], 0.004) == pytest.approx(0.01 / 3)
    # incommensurate lengths: the asked spacing is kept
    assert uniform_spacing([0.07, 0.07 * np.sqrt(2)], 0.01, max_divisions=50) == pytest.approx(0.01)
    spec = TrackModel(fidelity="solid", solid_section_edge_m=0.03, solid_station_spacing_m=0.0075)
    dx = station_spacing_m(spec)
    assert dx == pytest.approx(0.005)
    section = section_mesh("54E1", True, 0.03, ROW_Y_M)
    seat = 0.3
    _, xs = build_piece(spec, section, 0.0, 0.6, seat, True, True, spacing_m=dx)
    steps = np.diff(xs)
    assert np.allclose(steps, dx, rtol=1e-9, atol=1e-12)
    for x in (seat - COLUMN_SPACING_M, seat, seat + COLUMN_SPACING_M):
        assert np.min(np.abs(xs - x)) < 1e-12
