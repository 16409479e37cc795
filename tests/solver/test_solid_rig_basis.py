"""The solid rig's cut basis: the rail moves on soft blocks while the I-beam stays still.

Type 1 (styrofoam) carries the rail on two soft blocks, and the I-beam stands
on 1e10 N/m supports, so the lowest modes are the rail moving rigidly on its
blocks with the beam still. Each bay cut holds the rail section's nodes and
the beam node's dofs; its basis (solid_chain.finish_component, rigid()) holds
the rail's rigid motions with the beam still and the beam node's own unit
motions, so these modes come out right with the default interface modes. With
only the joint rigid motions (rail and beam together) in the basis, the
characteristic modes approximated "rail moves, beam still" and the sliding
mode of this model came out at 43.8 Hz instead of 3.96 Hz.

Smallest rig the schema allows: 0.4 m rail, 3 constraint positions (cuts at
0.1 and 0.3 m, so the middle bay, which has no block, chooses the basis as on
the full rig), half section, 6 mm quads, 20 mm stations.
"""

from __future__ import annotations

import numpy as np
import pytest

from railcorr.fe.sections import rig_rail_section
from railcorr.models.rig import CONSTRAINT_TYPES, STYROFOAM_INSET_M
from railcorr.models.solid_rig import build_solid_rig
from railcorr.schema import RigModel

SPEC = dict(preset="paper-rig", constraint=1, fidelity="solid", rail_length_m=0.4, constraint_count=3,
            solid_section_edge_m=0.006, solid_station_spacing_m=0.02, solid_half_section=True)


@pytest.fixture(scope="module")
def modes(tmp_path_factory):
    spec = RigModel(**SPEC)
    assert spec.solid_interface_modes == 40  # the default
    with pytest.MonkeyPatch.context() as mp:  # a private cache, so the bays are reduced here
        mp.setenv("RAILCORR_CACHE_DIR", str(tmp_path_factory.mktemp("cache")))
        res = build_solid_rig(spec).modal_analysis(100.0)
    return spec, res


def _rail_mass_kg(spec):
    # The rigid rail: density x the rig profile's area x length (the mesh's
    # simplified polygon has 0.33 % more area at 4 mm, less than the tolerance).
    return spec.density_kg_per_m3 * float(rig_rail_section().area_m2) * spec.rail_length_m


def test_type1_rail_slides_on_its_blocks_at_the_spring_mass_frequency(modes):
    spec, res = modes
    # Two blocks, each 0.3 kN/m along x (rig.CONSTRAINT_TYPES[1]), carrying the
    # rigid rail (0.96 kg): f = sqrt(2 k_x / m) / 2 pi = 3.97 Hz. The rail's
    # first elastic longitudinal mode is near 6 kHz, and the x springs act at
    # the foot, below the centroid, coupling the slide with a pitch held by
    # the far stiffer vertical springs: both shift f by far less than 0.1 %.
    # 2 % covers the mesh's area (above) and the discretisation.
    k_x = 2 * CONSTRAINT_TYPES[1]["longitudinal"][0]
    expected = np.sqrt(k_x / _rail_mass_kg(spec)) / (2 * np.pi)
    lon = [f for f, fam in zip(res.frequency_hz, res.families) if fam == "longitudinal"]
    assert lon, "no longitudinal mode below 100 Hz"
    # measured 3.964 Hz against 3.971 Hz (joint rigid motions only: 43.8 Hz)
    assert lon[0] == pytest.approx(expected, rel=0.02)
    assert res.frequency_hz[0] == pytest.approx(lon[0])  # and it is the lowest mode


def test_type1_rail_bounces_and_pitches_on_its_blocks(modes):
    spec, res = modes
    # Vertical: two blocks of 20 kN/m at STYROFOAM_INSET_M from the ends.
    # Bounce sqrt(2 k_z / m) / 2 pi = 32.4 Hz; pitch about the centre with the
    # blocks at +-a = +-(L / 2 - inset): sqrt(2 k_z a^2 / (m L^2 / 12)) / 2 pi =
    # 42.1 Hz (a rigid rail; its first free-free bending mode is far higher).
    k_z = CONSTRAINT_TYPES[1]["vertical"][0]
    m = _rail_mass_kg(spec)
    a = 0.5 * spec.rail_length_m - STYROFOAM_INSET_M
    bounce = np.sqrt(2 * k_z / m) / (2 * np.pi)
    pitch = np.sqrt(2 * k_z * a**2 / (m * spec.rail_length_m**2 / 12)) / (2 * np.pi)
    ver = [f for f, fam in zip(res.frequency_hz, res.families) if fam == "vertical"]
    # measured 32.36 and 41.98 Hz (joint rigid motions only: 47.5 and 53.2 Hz)
    assert ver[:2] == pytest.approx([bounce, pitch], rel=0.02)


def test_fewest_interface_modes_keep_the_whole_rigid_block(tmp_path, monkeypatch):
    # The schema's fewest interface modes (4) are fewer than the cut's block
    # (half section: 3 rail motions + the beam node's 3 free dofs): the basis
    # is then that block alone, all of it (no characteristic mode, no
    # truncation), and still holds the rail sliding on its blocks exactly.
    monkeypatch.setenv("RAILCORR_CACHE_DIR", str(tmp_path / "cache"))
    spec = RigModel(**{**SPEC, "solid_interface_modes": 4})
    model = build_solid_rig(spec)
    res = model.modal_analysis(100.0)
    sizes = model.info["solid"]
    m = sum(sizes["bay_fixed_interface_modes"])
    assert model.n == m + 2 * 6  # two cuts, 6 columns each
    k_x = 2 * CONSTRAINT_TYPES[1]["longitudinal"][0]
    expected = np.sqrt(k_x / _rail_mass_kg(spec)) / (2 * np.pi)
    assert res.frequency_hz[0] == pytest.approx(expected, rel=0.02)
