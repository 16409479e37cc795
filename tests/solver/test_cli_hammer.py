"""The ``railcorr`` command line on hammer studies: run, --out, presets, schema, bad input."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from railcorr.cli import main
from railcorr.results import read_item

ROOT = Path(__file__).resolve().parents[2]


def write(tmp_path, spec, name="study.json"):
    path = tmp_path / name
    path.write_text(json.dumps(spec))
    return str(path)


SMALL = {
    "kind": "hammer",
    "model": {"preset": "paper-rig", "constraint": 3, "element_length_m": 0.02},
    "direction": "x",
    "fmax_hz": 3000,
    "record_duration_s": 0.1,
}


def test_run_prints_summary_and_writes_arrays(tmp_path, capsys):
    out = tmp_path / "out"
    assert main(["run", write(tmp_path, SMALL), "--out", str(out)]) == 0
    summary = json.loads(capsys.readouterr().out)
    assert summary["kind"] == "hammer"
    for key in ("peaks", "ods", "excitation", "mode_count", "wall_time_s", "solver_version"):
        assert key in summary
    assert {"frequency_hz", "direction", "magnitude", "mode_frequency_hz", "family"} <= set(summary["peaks"][0])
    assert {"frequency_hz", "positions_m", "values"} <= set(summary["ods"][0])
    assert json.loads((out / "summary.json").read_text())["mode_count"] == summary["mode_count"]
    for name in ("frf", "frf_modal", "ods", "modes", "time_signals", "peaks"):
        item = read_item(out, name)  # allow_pickle=False inside
        assert item.name == name
    frf = read_item(out, "frf")
    assert np.iscomplexobj(frf.arrays["receptance_m_per_n"])
    assert len(frf.meta["rows"]) == frf.arrays["receptance_m_per_n"].shape[0]


def test_rig_example_runs(capsys):
    # The example study file, as shipped (paper rig, type 3, x, to 10 kHz).
    assert main(["run", str(ROOT / "examples" / "rig-hammer-type-3-x.json")]) == 0
    summary = json.loads(capsys.readouterr().out)
    assert summary["fmax_hz"] == 10000
    assert summary["peaks"] and all(p["direction"] == "x" for p in summary["peaks"])
    assert summary["impact_vs_modal_max_deviation"] < 0.01


@pytest.mark.parametrize(
    "change, field, allowed",
    [
        ({"model": {"preset": "paper-rig", "custom_constraint": {
            "vertical_stiffness_n_per_m": -1.0, "longitudinal_stiffness_n_per_m": 1.0, "lateral_stiffness_n_per_m": 1.0}}},
         "model.custom_constraint.vertical_stiffness_n_per_m", ">= 0"),
        ({"model": {"preset": "paper-track", "longitudinal": {"stiffness_n_per_m": -5.0}}},
         "model.longitudinal.stiffness_n_per_m", ">= 0"),
        ({"model": {"preset": "paper-bridge"}}, "model", "paper-track"),
        ({"model": {"preset": "paper-rig", "constraint": 6}}, "model.constraint", "5"),
        ({"fmax_hz": 1.0e6}, "fmax_hz", "20000"),
        ({"model": {"preset": "paper-rig"}, "excitation_position": 12}, "excitation_position", "10"),
        ({"impact_count": 0}, "impact_count", ">= 1"),
        ({"sample_rate_hz": 5000}, "fmax_hz", "2000 Hz"),  # above the analyser's 0.4 fs pass band
        ({"pulse_duration_s": 1e-3}, "fmax_hz", "1000 Hz"),  # a soft tip cannot excite 3 kHz
    ],
)
def test_bad_input_exits_nonzero_naming_field_and_range(tmp_path, capsys, change, field, allowed):
    spec = {**SMALL, **change}
    rc = main(["run", write(tmp_path, spec)])
    err = capsys.readouterr().err
    assert rc != 0
    assert f"error: {field}" in err
    assert allowed in err


def test_bad_input_through_the_console_script(tmp_path):
    # The installed entry point behaves the same as main() (exit status, stderr).
    spec = {**SMALL, "model": {"preset": "paper-rig", "constraint": 6}}
    proc = subprocess.run(
        [sys.executable, "-m", "railcorr.cli", "run", write(tmp_path, spec)],
        capture_output=True, text=True, timeout=120,
    )
    assert proc.returncode != 0
    assert "model.constraint" in proc.stderr
    assert proc.stdout == ""


def test_presets_and_schema(capsys):
    assert main(["presets"]) == 0
    presets = json.loads(capsys.readouterr().out)
    names = {p["preset"] for p in presets}
    assert names == {"paper-track", "paper-rig"}
    rig = next(p for p in presets if p["preset"] == "paper-rig")
    assert rig["defaults"]["rail_length_m"] == 1.6
    assert main(["schema"]) == 0
    schema = json.loads(capsys.readouterr().out)
    text = json.dumps(schema)
    assert "HammerStudy" in text and "pulse_duration_s" in text
