"""Bad vehicle-track input exits non-zero naming the field and the allowed range (issue 3)."""

import json

import pytest

from railcorr.cli import main


@pytest.mark.parametrize(
    ("change", "field", "allowed"),
    [
        ({"speed_kmh": 0}, "speed_kmh", "> 0"),
        ({"speed_kmh": 501}, "speed_kmh", "<= 500"),
        ({"friction_coefficient": 1.2}, "friction_coefficient", "<= 1"),
        ({"traction_coefficient": 0.5, "friction_coefficient": 0.4}, "traction_coefficient", "below"),
        ({"model": {"preset": "paper-track", "longitudinal": "type-IV"}}, "model.longitudinal", ""),
    ],
)
def test_bad_input_names_field(tmp_path, capsys, change, field, allowed):
    study = {"kind": "vehicle_track", "model": {"preset": "paper-track", "longitudinal": "degraded"}}
    study.update(change)
    path = tmp_path / "study.json"
    path.write_text(json.dumps(study))
    assert main(["run", str(path)]) != 0
    err = capsys.readouterr().err
    assert f"error: {field}" in err
    assert allowed in err
