"""Hex8 solid element: patch test, locking, bar and beam modes, rigid-body modes.

References: the patch test (Irons; Taylor, Beresford & Wilson 1976), the
Timoshenko cantilever deflection P L^3 / (3 E I) + P L / (kappa G A), the
rod frequencies n c / (2 L) and the project's own Timoshenko beam element
(itself verified against closed forms in test_modal_beams.py).
"""

from __future__ import annotations

import numpy as np
import pytest
import scipy.linalg as sla
import scipy.sparse.linalg as spla

from railcorr.fe import textbook as tb
from railcorr.fe.hex8 import hex8_mass, hex8_stiffness, hex8_volume
from railcorr.fe.solid_mesh import box_mesh

from conftest import STEEL, beam_structure, rectangle_section

E, NU, RHO = STEEL.young_modulus_pa, STEEL.poisson_ratio, STEEL.density_kg_per_m3


def _distorted_box(seed=1, interior_only=False):
    """3 x 3 x 3 unit-cube mesh with nodes moved randomly by up to 0.12 of an element.

    ``interior_only``: only the 8 interior nodes move (the mesh still tiles the cube).
    """
    mesh = box_mesh(1.0, 1.0, 1.0, 3, 3, 3)
    rng = np.random.default_rng(seed)
    shift = rng.uniform(-0.04, 0.04, mesh.nodes_xyz_m.shape)
    if interior_only:
        xyz = mesh.nodes_xyz_m
        shift[~np.all((xyz > 0.2) & (xyz < 0.8), axis=1)] = 0.0
    mesh.nodes_xyz_m = mesh.nodes_xyz_m + shift
    return mesh


@pytest.mark.parametrize("incompatible", [True, False])
def test_constant_strain_patch_test_on_a_distorted_mesh(incompatible):
    mesh = _distorted_box()
    K, _ = mesh.assemble(E, NU, RHO, incompatible=incompatible)
    # A general linear field u = a + A x (all six strains non-zero).
    a = np.array([1e-4, -2e-4, 3e-4])
    grad = np.array([[1.0, 0.3, -0.2], [0.1, -0.5, 0.4], [0.25, -0.15, 0.8]]) * 1e-3
    exact = (a + mesh.nodes_xyz_m @ grad.T).ravel()
    xyz = mesh.nodes_xyz_m
    interior = np.flatnonzero(np.all((xyz > 0.2) & (xyz < 0.8), axis=1))
    assert len(interior) == 8
    free = mesh.dofs(interior)
    fixed = np.setdiff1d(np.arange(mesh.dof_count), free)
    kff = K[free][:, free].toarray()
    u_free = np.linalg.solve(kff, -K[free][:, fixed] @ exact[fixed])
    # Round-off level: the condensation and solve lose a few digits at most.
    assert np.max(np.abs(u_free - exact[free])) < 1e-10 * np.max(np.abs(exact))


def test_element_volume_mass_and_symmetry():
    mesh = _distorted_box(2, interior_only=True)
    xyz = mesh.nodes_xyz_m[mesh.hexes]
    assert hex8_volume(xyz).sum() == pytest.approx(1.0, rel=1e-12)  # the distorted mesh still tiles the cube
    for lumped in (False, True):
        m = hex8_mass(xyz, RHO, lumped=lumped)
        # Total translational mass: 1^T M_x 1 = rho V for each direction.
        assert m[:, 0::3, 0::3].sum() == pytest.approx(RHO, rel=1e-12)
    k = hex8_stiffness(xyz, E, NU)
    assert np.allclose(k, np.transpose(k, (0, 2, 1)), rtol=0, atol=1e-9 * np.abs(k).max())


def _cantilever_tip_deflection(incompatible, h=0.1):
    """Mean tip deflection (m) of a 10 x 1 x 1 element cantilever under a tip shear, and Timoshenko's."""
    length, b, force = 1.0, 0.1, 1000.0
    mesh = box_mesh(length, b, h, 10, 1, 1)
    K, _ = mesh.assemble(E, NU, RHO, incompatible=incompatible)
    x = mesh.nodes_xyz_m[:, 0]
    clamped = mesh.dofs(np.flatnonzero(x < 1e-9))
    tip = np.flatnonzero(x > length - 1e-9)
    f = np.zeros(mesh.dof_count)
    f[mesh.dofs(tip, 2)] = force / len(tip)
    free = np.setdiff1d(np.arange(mesh.dof_count), clamped)
    u = spla.spsolve(K[free][:, free].tocsc(), f[free])
    full = np.zeros(mesh.dof_count)
    full[free] = u
    w_tip = full[mesh.dofs(tip, 2)].mean()
    inertia = b * h**3 / 12
    shear = E / (2 * (1 + NU))
    timoshenko = force * length**3 / (3 * E * inertia) + force * length / (5 / 6 * shear * b * h)
    return w_tip, timoshenko


@pytest.mark.parametrize("depth_m, locked_ratio_below", [(0.1, 0.7), (0.025, 0.2)])
def test_cantilever_incompatible_modes_match_timoshenko_while_full_integration_locks(depth_m, locked_ratio_below):
    w_icm, ref = _cantilever_tip_deflection(True, depth_m)
    w_full, _ = _cantilever_tip_deflection(False, depth_m)
    # One element through the depth: the incompatible modes represent linear
    # bending strain exactly in rectangular elements; what is left is the
    # fully clamped root (Poisson contraction held there), 1.5 % at
    # L/h = 10 (measured 0.985) -> 3 % tolerance.
    assert w_icm / ref == pytest.approx(1.0, abs=0.03)
    # Shear locking of the plain trilinear element: too stiff, worse as the
    # elements get slender (measured 0.64 for cubes at L/h = 10, 0.13
    # for 4:1 elements at L/h = 40; Cook et al. sec. 6.6).
    assert w_full / ref < locked_ratio_below


def test_free_free_bar_longitudinal_modes():
    length, b = 1.0, 0.04
    mesh = box_mesh(length, b, b, 30, 1, 1)
    K, M = mesh.assemble(E, NU, RHO)
    vals = sla.eigh(K.toarray(), M.toarray(), eigvals_only=True, subset_by_index=[0, 40])
    freq = np.sqrt(np.clip(vals, 0, None)) / (2 * np.pi)
    ref = tb.rod_hz(np.arange(1, 4), length, E, RHO)
    # Pick the solid frequencies nearest each rod frequency (bending modes interleave).
    found = np.array([freq[np.argmin(np.abs(freq - r))] for r in ref])
    # Consistent mass over-estimates by about (n pi / N)^2 / 24 (0.5 % at
    # n = 3, N = 30); lateral inertia (Love) lowers by nu^2 (n pi r / L)^2 / 2,
    # 1e-3 here: 1 % covers both.
    assert np.allclose(found, ref, rtol=0.01)


def test_rigid_body_modes_of_a_free_solid():
    mesh = box_mesh(0.4, 0.1, 0.2, 4, 2, 2)
    K, M = mesh.assemble(E, NU, RHO)
    vals = sla.eigh(K.toarray(), M.toarray(), eigvals_only=True, subset_by_index=[0, 6])
    freq = np.sqrt(np.abs(vals)) / (2 * np.pi)
    # Six zero frequencies to round-off (relative to the first elastic one).
    assert np.all(freq[:6] < 1e-4 * freq[6])
    assert freq[6] > 100.0


def test_bending_modes_of_a_short_free_free_bar_match_the_timoshenko_beam_model():
    length, b, h = 0.4, 0.03, 0.06  # L/h = 6.7: shear and rotary inertia matter
    mesh = box_mesh(length, b, h, 24, 2, 4)
    K, M = mesh.assemble(E, NU, RHO)
    vals, vecs = sla.eigh(K.toarray(), M.toarray(), subset_by_index=[6, 25])
    freq = np.sqrt(vals) / (2 * np.pi)
    mv = M @ vecs
    z_fraction = np.sum((vecs * mv)[2::3], axis=0) / np.sum(vecs * mv, axis=0)
    solid_vertical = freq[z_fraction > 0.7][:2]
    # The same bar as 40 Timoshenko beam elements (kappa = 5/6), free-free.
    s, _, _ = beam_structure(length, 40, rectangle_section(b, h), STEEL)
    Kb, Mb, _, free = s.assemble()
    bv, bvec = sla.eigh(Kb.toarray(), Mb.toarray())
    bfreq = np.sqrt(np.clip(bv, 0, None)) / (2 * np.pi)
    bm = Mb @ bvec
    local = free % 6
    wz = np.sum((bvec * bm)[local == 2], axis=0) / np.maximum(np.sum(bvec * bm, axis=0), 1e-300)
    beam_vertical = bfreq[(wz > 0.5) & (bfreq > 1.0)][:2]
    # kappa = 5/6 versus the 3D elasticity of a deep bar, the anticlastic
    # cross-section (absent from the beam) and the coarse 2 x 4 section mesh:
    # the solid sits within about 2 % of the beam; 3 % tolerance.
    assert np.allclose(solid_vertical, beam_vertical, rtol=0.03)
