"""Free 54E1 rail in solid fidelity (CMS chain of four 0.6 m pieces) against the beam and the rod.

The solid is the half section (symmetry plane) on a coarse gmsh mesh, cut
into four pieces reduced by Craig-Bampton with 40 characteristic
constraint modes per cut, i.e. the presets' pipeline without supports. The
beam is the project's Timoshenko beam (Vlasov torsion) with the properties
of the same polygon (railcorr.fe.sections.profile_properties), 10 mm
elements. Below 1.5 kHz the section stays rigid in its plane, so the two
must agree (physics brief sec. 2); the longitudinal modes must be the rod's
n c / 2L.
"""

from __future__ import annotations

import numpy as np
import pytest

from railcorr.fe.assembly import Material, Structure
from railcorr.fe.sections import beam_section_from, profile_properties
from railcorr.models.common import add_rail
from railcorr.models.solid_chain import free_rail_component, section_mesh, stations
from railcorr.models.solid_track import ROW_Y_M
from railcorr.solvers import cms
from railcorr.solvers.modal import solve_modes

E_PA, NU, RHO = 210e9, 0.3, 7850.0
LENGTH_M = 2.4
PIECES = 4
EDGE_M = 0.02
DX_M = 0.02
BAND_HZ = 1500.0
CUTOFF_HZ = 10000.0


@pytest.fixture(scope="module")
def solid():
    section = section_mesh("54E1", True, EDGE_M, ROW_Y_M)
    piece_len = LENGTH_M / PIECES
    comps = []
    for j in range(PIECES):
        x = stations(j * piece_len, (j + 1) * piece_len, [], DX_M)
        comps.append(free_rail_component(section, x, E_PA, NU, RHO, True, j > 0, j < PIECES - 1)[0])
    # Fixed-interface modes to 3 x the highest mode checked (3.2 kHz; docs/solid.md).
    inner = cms.craig_bampton(comps[1], CUTOFF_HZ, interface=cms.characteristic_modes(40))
    psi = inner["psi_right"]
    reduced = [cms.craig_bampton(comps[0], CUTOFF_HZ, interface=(None, psi)), inner, inner,
               cms.craig_bampton(comps[-1], CUTOFF_HZ, interface=(psi, None))]
    freq, _, fractions, rigid = cms.chain_modes(cms.assemble_chain(reduced), 3500.0)
    return freq, fractions, rigid


@pytest.fixture(scope="module")
def beam():
    props = profile_properties("54E1", NU)
    section = beam_section_from(props, "54E1 polygon")
    s = Structure()
    nodes = add_rail(s, np.linspace(0.0, LENGTH_M, 241), section, Material(E_PA, NU, RHO), warping=True)
    K, M, _, free = s.assemble()
    vals, vecs, _ = solve_modes(K, M, 3500.0)
    freq = np.sqrt(np.clip(vals, 0, None)) / (2 * np.pi)
    keep = freq > 0.1
    freq, vecs = freq[keep], vecs[:, keep]
    index = -np.ones(6 * s.node_count, int)
    index[free] = np.arange(free.size)
    energy = vecs * (M @ vecs)
    axial = energy[index[6 * nodes]].sum(axis=0)
    vertical = energy[index[6 * nodes + 2]].sum(axis=0) + energy[index[6 * nodes + 4]].sum(axis=0)
    total = energy.sum(axis=0)
    return freq, axial / total, vertical / total


def test_solid_has_one_rigid_body_mode_per_symmetric_motion(solid):
    # Half section: x and z translation and pitch are the symmetric rigid-body modes.
    assert solid[2] == 3


def test_longitudinal_modes_are_n_c_over_2L(solid):
    freq, fractions, _ = solid
    lon = freq[fractions[:, 0] > 0.9][:3]
    rod = np.arange(1, 4) * np.sqrt(E_PA / RHO) / (2 * LENGTH_M)
    # 0.5 %: the Rayleigh-Love (Poisson) correction of a 3D rod is
    # (n pi nu r_p / L)^2 / 2 = 0.2 % at n = 3 (polar radius of gyration
    # r_p ~ 50 mm), and 20 mm stations add about (k h)^2 / 24 = 0.1 %.
    assert np.allclose(lon, rod, rtol=5e-3), (lon, rod)


def test_solid_matches_beam_below_1500_hz(solid, beam):
    fs, frs, _ = solid
    fb, axial, vertical = beam
    for beam_mask, solid_col in ((axial > 0.9, 0), (vertical > 0.9, 1)):
        ref = fb[beam_mask & (fb < BAND_HZ)]
        got = fs[frs[:, solid_col] > 0.5][: ref.size]
        assert ref.size >= 1
        # Issue 9: within 0.5 % below 1.5 kHz (longitudinal and vertical).
        assert np.allclose(got, ref, rtol=5e-3), (solid_col, got, ref)


def test_chain_modes_lie_on_the_safe_dispersion_curves(solid):
    # The paper's Fig. 11 method: a free rail's longitudinal modes are
    # standing waves at k = n pi / L, so they must fall on the SAFE curve of
    # the same section mesh; the chain's stations (20 mm) add the hex8's
    # axial discretisation error, (k h)^2 / 24 < 3e-4 here. Tolerance 0.3 %.
    from railcorr.post.safe import safe_dispersion

    freq, fractions, _ = solid
    lon = freq[fractions[:, 0] > 0.9][:3]
    k = np.arange(1, 4) * np.pi / LENGTH_M
    disp = safe_dispersion(section_mesh("54E1", True, EDGE_M, ROW_Y_M), k, E_PA, NU, RHO, branches=6, half=True)
    curve = np.array([b[0] for b in disp.branch(0)])
    assert np.allclose(lon, curve, rtol=3e-3), (lon, curve)
