"""Studies in solid fidelity: same summary keys as beam fidelity, through ``railcorr run``; the cache.

Small models only (a 4-span track and a 0.4 m rig on coarse meshes); the
full-size runs are in docs/solid.md (docs/make_solid.py --studies).
"""

from __future__ import annotations

import json

import numpy as np
import pytest

from railcorr.cli import main
from railcorr.schema import parse_study
from railcorr.studies import run_study

TRACK = {"preset": "paper-track", "span_count": 4, "longitudinal": "type-II",
         "solid_section_edge_m": 0.02, "solid_station_spacing_m": 0.02}
RIG = {"preset": "paper-rig", "constraint": 3, "rail_length_m": 0.4, "constraint_count": 2,
       "solid_section_edge_m": 0.006, "solid_station_spacing_m": 0.02, "solid_fixed_interface_hz": 12000.0,
       "solid_half_section": True}


@pytest.fixture(autouse=True)
def cache_dir(tmp_path, monkeypatch):
    monkeypatch.setenv("RAILCORR_CACHE_DIR", str(tmp_path / "cache"))
    return tmp_path / "cache"


def _keys(d, prefix=""):
    return {prefix + k for k in d}


def test_track_modal_solid_through_the_cli(tmp_path, capsys, cache_dir):
    spec = {"kind": "modal", "model": {**TRACK, "fidelity": "solid"}, "fmax_hz": 2000.0}
    path = tmp_path / "study.json"
    path.write_text(json.dumps(spec))
    assert main(["run", str(path)]) == 0
    solid = json.loads(capsys.readouterr().out)
    beam = run_study(parse_study({**spec, "model": {**TRACK, "fidelity": "beam"}})).summary
    assert _keys(solid) == _keys(beam)
    assert solid["model"]["fidelity"] == "solid"
    assert solid["family_counts"]["longitudinal"] >= 1
    # The lowest longitudinal mode (type-II springs, 125 MN/m per seat) is
    # the rail sliding on its fastenings. The beam holds plane sections, a
    # kinematic constraint of the solid, so by Rayleigh's principle its
    # frequency is not lower; 1 % margin for the different mass and mesh.
    # (Measured here: solid 10 % lower, the foot and web shearing between
    # the springs and the head.)
    lon_s = [m["frequency_hz"] for m in solid["modes"] if m["family"] == "longitudinal"][0]
    lon_b = [m["frequency_hz"] for m in beam["modes"] if m["family"] == "longitudinal"][0]
    assert lon_s < 1.01 * lon_b
    # The reduced pieces are cached: a second run reads them (3 distinct pieces),
    # and the chain's modes too (one eigensolution for this cut-off).
    assert len(list(cache_dir.glob("solid-track-cb/*.npz"))) == 3
    assert len(list(cache_dir.glob("solid-chain-modes/*.npz"))) == 1
    again = run_study(parse_study(spec)).summary
    assert [m["frequency_hz"] for m in again["modes"]] == [m["frequency_hz"] for m in solid["modes"]]
    # another cut-off is another eigensolution
    run_study(parse_study({**spec, "fmax_hz": 1500.0}))
    assert len(list(cache_dir.glob("solid-chain-modes/*.npz"))) == 2


def test_rig_hammer_solid_has_the_beam_summary_keys():
    spec = {"kind": "hammer", "direction": "x", "fmax_hz": 3000.0, "impact_count": 2}
    solid = run_study(parse_study({**spec, "model": {**RIG, "fidelity": "solid"}}))
    beam = run_study(parse_study({**spec, "model": {**RIG, "fidelity": "beam"}}))
    assert _keys(solid.summary) == _keys(beam.summary)
    assert [i.name for i in solid.items] == [i.name for i in beam.items]
    assert solid.summary["model"]["fidelity"] == "solid"
    # The simulated impact FRF follows the modal FRF of the same reduced model.
    assert solid.summary["impact_vs_modal_max_deviation"] < 0.05
    frf = next(i for i in solid.items if i.name == "frf_modal").arrays["receptance_m_per_n"]
    assert np.all(np.isfinite(frf))


def test_solid_rejects_a_lateral_hammer_on_half_a_section():
    spec = {"kind": "hammer", "direction": "y", "fmax_hz": 3000.0, "impact_count": 2,
            "model": {**RIG, "fidelity": "solid"}}
    with pytest.raises(ValueError, match="solid_half_section"):
        run_study(parse_study(spec))


def test_rolling_studies_in_solid_fidelity_keep_the_run_length_bound():
    # solid fidelity is accepted for rolling studies (tests/solver/test_solid_vehicle.py);
    # the wheel must still stay in the fine zone (2.12 m from O on 4 spans)
    parse_study({"kind": "vehicle_track", "model": {**TRACK, "fidelity": "solid"}, "run_length_m": 2.0})
    with pytest.raises(ValueError, match="run_length_m"):
        parse_study({"kind": "vehicle_track", "model": {**TRACK, "fidelity": "solid"}, "run_length_m": 2.5})
