"""The vehicle_track and constraint_comparison studies end to end on a short track."""

import numpy as np
import pytest

from railcorr.schema import parse_study
from railcorr.studies import StudyCancelled, run_study

SMALL = {"preset": "paper-track", "span_count": 8, "longitudinal": "degraded"}


def _study(**extra):
    data = {"kind": "vehicle_track", "model": SMALL, "run_length_m": 0.3, "mode_fmax_hz": 2000.0}
    data.update(extra)
    return parse_study(data)


@pytest.fixture(scope="module")
def result():
    return run_study(_study())


def test_summary_keys_and_physics(result):
    s = result.summary
    for key in ("longitudinal_force", "normal_force"):
        assert {"mean_n", "fluctuation_rms_n", "peaks"} <= set(s[key])
    assert {"fluctuation_rms_m", "peaks"} <= set(s["wear"])
    assert isinstance(s["mode_matches"], list)
    q = 10450.0 * 9.81  # default wheel + bogie + car body masses times g
    # Mean forces: the static load and the set traction 0.15 Q. The analysed
    # window (0.1-0.28 m) is shorter than a sleeper span (0.6 m), so the
    # span-periodic part of the normal force (the wheel following the rail's
    # varying deflection) does not average out: a few per cent, 5 % bound.
    assert s["normal_force"]["mean_n"] == pytest.approx(q, rel=0.05)
    assert s["longitudinal_force"]["mean_n"] == pytest.approx(0.15 * q, rel=0.02)
    for peak in s["longitudinal_force"]["peaks"]:
        assert 20.0 <= peak["wavelength_mm"] <= 80.0
        # Eq. 5 with v = 140 km/h
        assert peak["frequency_hz"] == pytest.approx((140 / 3.6) / (peak["wavelength_mm"] / 1e3), rel=1e-12)
    for match in s["mode_matches"]:
        assert match["family"] == "longitudinal"


def test_items_layout(result):
    forces = result.item("contact_forces")
    assert forces.type == "signals"
    n = forces.arrays["x_m"].shape
    for col in forces.meta["columns"]:
        assert forces.arrays[col].shape == n
    bp = forces.arrays["longitudinal_force_bandpassed_n"]
    assert abs(bp.mean()) < 0.05 * bp.std() + 1e-9  # a band-pass has (nearly) no mean
    wear = result.item("wear")
    assert np.all(wear.arrays["wear_m"] > 0)
    assert result.item("spectrum").type == "spectrum"
    assert result.item("mode_matches").type == "table"


def test_stop_request_cancels():
    calls = {"n": 0}

    def stop():
        calls["n"] += 1
        return calls["n"] > 2

    with pytest.raises(StudyCancelled):
        run_study(_study(), should_stop=stop)


def test_comparison_orders_and_ranks():
    study = parse_study({"kind": "constraint_comparison", "model": SMALL, "run_length_m": 0.2,
                         "mode_fmax_hz": 1500.0, "constraints": ["type-I", "type-III"]})
    res = run_study(study)
    rows = res.summary["results"]
    assert [r["constraint"] for r in rows] == ["type-I", "type-III"]
    assert sorted(r["rank"] for r in rows) == [1, 2]
    assert res.summary["ranking"][0] == min(rows, key=lambda r: r["longitudinal_force"]["fluctuation_rms_n"])["constraint"]
    assert res.item("comparison").type == "table"
    assert res.item("contact_forces_type-III").type == "signals"
