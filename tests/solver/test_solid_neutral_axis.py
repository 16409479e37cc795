"""The solid chain's neutral-axis operator (``where="axis"``): the section's mean axial displacement.

One 0.6 m piece of free 54E1 rail (half section, 20 mm mesh and stations)
with a cut at its left end, reduced by plain Craig-Bampton (every cut dof
kept, fixed-interface modes to 8 kHz) and read through a
:class:`~railcorr.models.solid_chain.SolidChainModel`, as the presets do.
Static loads on the piece are applied in reduced coordinates through the
output rows themselves (the reduced load of a physical load ``F = R^T f``
is ``(R T)^T f``, the reduced output rows), and the readings add the
pieces' residual flexibility, so that the static response is the
unreduced solid's (tests/solver/test_cms.py).
"""

from __future__ import annotations

import numpy as np
import pytest

from railcorr.models.solid_chain import SolidChainModel, free_rail_component, head_crown_nodes, section_mesh, stations
from railcorr.models.solid_track import ROW_Y_M
from railcorr.solvers import cms

E_PA, NU, RHO = 210e9, 0.3, 7850.0
LENGTH_M = 0.6
EDGE_M = 0.02
CUTOFF_HZ = 8000.0
P_N = 1e5


def _section_properties(section, half: bool):
    """Area (m^2), centroid height (m) and second moment about the horizontal centroid axis (m^4) of the quad mesh."""
    p = section.nodes_yz_m[section.quads]
    y, z = p[..., 0], p[..., 1]
    y1, z1 = np.roll(y, -1, axis=1), np.roll(z, -1, axis=1)
    cross = y * z1 - y1 * z
    area = 0.5 * cross.sum()
    zc = np.sum((z + z1) * cross) / 6.0 / area
    izz = np.sum((z**2 + z * z1 + z1**2) * cross) / 12.0 - area * zc**2
    s = 2.0 if half else 1.0
    return s * area, zc, s * izz


@pytest.fixture(scope="module")
def piece():
    section = section_mesh("54E1", True, EDGE_M, ROW_Y_M)
    x = stations(0.0, LENGTH_M, [], EDGE_M)
    comp, xs = free_rail_component(section, x, E_PA, NU, RHO, True, True, False)
    reduced = cms.craig_bampton(comp, CUTOFF_HZ, interface=None)
    chain = cms.assemble_chain([reduced])
    model = SolidChainModel("free-rail", chain, [reduced["outputs"]], [xs], 0.0, [], True, {})
    model.output_residuals = [reduced["output_residual"]]
    # component (0 x, 1 y, 2 z) of each left-cut dof: the free dofs are the
    # piece's dofs less the symmetry plane's y dofs, in order
    ns = len(section.nodes_yz_m)
    y_all = np.tile(section.nodes_yz_m[:, 0], xs.size)
    fixed = 3 * np.flatnonzero(np.abs(y_all) < 1e-9) + 1
    free = np.setdiff1d(np.arange(3 * ns * xs.size), fixed)
    cut_comp = free[np.asarray(comp.left)] % 3
    return dict(section=section, comp=comp, xs=xs, reduced=reduced, model=model, cut_comp=cut_comp)


def _static(piece, keep, load_row):
    """Static reduced solution under a unit load P on output row ``load_row``, and the residual load vector."""
    model, o = piece["model"], piece["reduced"]["outputs"]
    f = P_N * o[load_row]
    q = np.zeros(model.n)
    q[keep] = np.linalg.solve(model.K.toarray()[np.ix_(keep, keep)], f[keep])
    fr = np.zeros(o.shape[0])
    fr[load_row] = P_N
    return q, fr


def _read(piece, q, fr, x, where):
    model = piece["model"]
    return model.displacement_operator(x, "x", where) @ q + model.output_operator(x, "x", where) @ (model.residual_matrix() @ fr)


def test_rows_read_translation_and_centroid():
    """On the unreduced rows: weights sum to 1 per station, and a plane-section rotation about the centroid reads 0."""
    section = section_mesh("54E1", True, EDGE_M, ROW_Y_M)
    x = stations(0.0, 0.1, [], EDGE_M)
    comp, xs = free_rail_component(section, x, E_PA, NU, RHO, True, False, False)
    ns, nst = len(section.nodes_yz_m), xs.size
    rows = comp.outputs.tocsr()
    assert rows.shape[0] == 4 * nst  # 3 crown rows per station, then one axial row per station
    axis = rows[3 * nst:]
    y_all = np.tile(section.nodes_yz_m[:, 0], nst)
    z_all = np.tile(section.nodes_yz_m[:, 1], nst)
    fixed = 3 * np.flatnonzero(np.abs(y_all) < 1e-9) + 1
    free = np.setdiff1d(np.arange(3 * ns * nst), fixed)
    node, comp_of = free // 3, free % 3
    _, zc, _ = _section_properties(section, True)
    u_rigid = (comp_of == 0).astype(float)
    u_rot = np.where(comp_of == 0, z_all[node] - zc, 0.0)
    # Exact to round-off: the lumped weights are the nodal areas int N_i dA,
    # so the weighted mean of any field linear over the section is its value
    # at the (polygon) centroid.
    assert np.allclose(axis @ u_rigid, 1.0, rtol=0, atol=1e-12)
    assert np.max(np.abs(axis @ u_rot)) < 1e-12
    # the crown reads the rotation at its own height
    top = section.nodes_yz_m[head_crown_nodes(section), 1]
    assert np.allclose(rows[0:3 * nst:3] @ u_rot, top - zc, rtol=1e-12)


def test_rigid_axial_translation_is_read_exactly(piece):
    # The left cut translated by 1 along x, no modal motion: the constraint
    # modes of a free piece carry a rigid cut motion rigidly inside.
    model = piece["model"]
    m = int(piece["reduced"]["sizes"][0])
    q = np.zeros(model.n)
    q[m + np.flatnonzero(piece["cut_comp"] == 0)] = 1.0
    x = np.linspace(0.0, LENGTH_M, 47)  # between stations as well
    assert np.allclose(model.displacement_operator(x, "x", "axis") @ q, 1.0, rtol=0, atol=1e-10)


def test_axial_end_load_gives_p_x_over_ea(piece):
    """Uniform traction P on the free end, u = 0 on the cut: u = P x / (E A) on the axis."""
    model, xs = piece["model"], piece["xs"]
    m = int(piece["reduced"]["sizes"][0])
    nst = xs.size
    cut = piece["cut_comp"]
    # u = 0 over the cut, w = 0 at one of its nodes (the rest of the rigid
    # motion; v is held by the symmetry plane): the cut's Poisson
    # contraction stays free, so the exact solution is the uniform bar.
    held = np.concatenate([m + np.flatnonzero(cut == 0), [m + np.flatnonzero(cut == 2)[0]]])
    keep = np.setdiff1d(np.arange(model.n), held)
    # A uniform traction's consistent nodal loads are P int N_i dA / A: P
    # times the end station's axial row.
    q, fr = _static(piece, keep, 3 * nst + nst - 1)
    area, _, _ = _section_properties(piece["section"], True)
    x = np.linspace(0.0, LENGTH_M, 61)
    exact = P_N * x / (E_PA * area)
    axis = _read(piece, q, fr, x, "axis")
    crown = _read(piece, q, fr, x, "head_top")
    # Trilinear (incompatible-mode) hex8 reproduce a linear displacement
    # field exactly (patch test), the residual flexibility completes the
    # reduced static solution exactly for plain Craig-Bampton, and the field
    # is linear in x between stations: round-off only (measured 3e-14). The
    # uniform bar moves the crown alike.
    assert np.max(np.abs(axis - exact)) < 1e-9 * exact.max()
    assert np.max(np.abs(crown - exact)) < 1e-9 * exact.max()
    # the residual rows of the axial outputs matter: without them the
    # truncated modes' share is missing (measured 10 %)
    bare = model.displacement_operator(x, "x", "axis") @ q
    assert np.max(np.abs(bare - exact)) > 1e-2 * exact.max()


def test_bending_moves_the_crown_not_the_axis(piece):
    """Cantilever (cut clamped) under a vertical crown load at its free end."""
    model, xs = piece["model"], piece["xs"]
    m = int(piece["reduced"]["sizes"][0])
    q, fr = _static(piece, np.arange(m), 3 * (xs.size - 1) + 2)
    x = np.linspace(0.0, LENGTH_M, 61)
    axis = _read(piece, q, fr, x, "axis")
    crown = _read(piece, q, fr, x, "head_top")
    # Beam theory: the axis does not stretch in bending (N = 0 in every
    # section), the crown moves by -h theta with theta = P (L x - x^2 / 2) / (E I).
    _, zc, inertia = _section_properties(piece["section"], True)
    h = piece["section"].nodes_yz_m[head_crown_nodes(piece["section"]), 1] - zc
    theta = P_N * (LENGTH_M * x - x**2 / 2) / (E_PA * inertia)
    # Away from the clamp and the load (at least one rail height, 0.16 m,
    # from each: Saint-Venant), the solid's axis reading is what the clamp's
    # held Poisson contraction and the point load's local field leave: measured
    # 3.0e-4 of the crown's largest reading there (5e-3 at the load point).
    mid = (x >= 0.16 - 1e-9) & (x <= LENGTH_M - 0.16 + 1e-9)
    assert np.max(np.abs(axis[mid])) < 1e-3 * np.max(np.abs(crown[mid]))
    # The crown's reading is the rotation's: within 5 % of -h theta (measured
    # 2.3 %: the solid's shear and section deformation besides the beam).
    assert np.max(np.abs(crown[mid] + h * theta[mid])) < 0.05 * np.max(np.abs(h * theta[mid]))


def test_axis_reads_x_only(piece):
    model = piece["model"]
    with pytest.raises(ValueError):
        model.displacement_operator([0.1], "z", "axis")
    with pytest.raises(ValueError):
        model.displacement_operator([0.1], "x", "foot")
