"""The hammer study end to end on small rig models (coarse elements, low fmax)."""

from __future__ import annotations

import numpy as np
import pytest

from railcorr.schema import parse_study
from railcorr.studies import StudyCancelled, run_study

C_STEEL_M_PER_S = np.sqrt(210e9 / 7850.0)  # longitudinal bar wave speed of the rig rail


def small_rig(**over):
    spec = {
        "kind": "hammer",
        "model": {"preset": "paper-rig", "constraint": 1, "element_length_m": 0.02},
        "direction": "x",
        "fmax_hz": 6000.0,
        "record_duration_s": 0.16,
    }
    spec.update(over)
    return parse_study(spec)


@pytest.fixture(scope="module")
def free_rig_result():
    calls = []
    result = run_study(small_rig(), progress=lambda f, phase: calls.append((f, phase)))
    return result, calls


def test_items_and_layouts(free_rig_result):
    result, _ = free_rig_result
    names = {it.name: it for it in result.items}
    assert set(names) >= {"frf", "frf_modal", "ods", "modes", "time_signals", "peaks"}
    frf = names["frf"]
    rows = frf.meta["rows"]
    assert len(rows) == 30 and {r["direction"] for r in rows} == {"x", "y", "z"}  # 10 accelerometers x 3
    nf = frf.arrays["frequency_hz"].size
    assert frf.arrays["receptance_m_per_n"].shape == (30, nf)
    assert frf.arrays["coherence"].shape == (30, nf)
    assert frf.arrays["frequency_hz"][-1] <= 6000.0
    assert frf.meta["reference"] == {"position": 1, "direction": "x", "x_m": 0.0}
    assert names["frf_modal"].arrays["receptance_m_per_n"].shape == (30, nf)
    assert names["time_signals"].arrays["force_n"].dtype == np.float32
    # the frequency resolution is 1 / record length
    assert frf.arrays["frequency_hz"][1] - frf.arrays["frequency_hz"][0] == pytest.approx(1 / 0.16)


def test_impact_frf_follows_modal_frf_in_the_study(free_rig_result):
    # The study reports the issue-2 check on its own model: the impact FRF
    # against the modal FRF through the same window. Same budget as
    # test_impact (leakage of the 1 % window remainder at the lowest lines):
    # 1 % of each row's peak.
    result, _ = free_rig_result
    assert result.summary["impact_vs_modal_max_deviation"] < 0.01


def test_peaks_odss_and_free_rail_dispersion(free_rig_result):
    result, _ = free_rig_result
    s = result.summary
    assert s["peaks"] and all(p["direction"] == "x" for p in s["peaks"])
    df = s["frequency_resolution_hz"]
    for p in s["peaks"]:
        assert abs(p["frequency_hz"] - p["mode_frequency_hz"]) < 3 * df  # a few lines (modal damping 0.5 %)
    # ODS at each peak = Im of the x receptance along the positions (Eq. 3)
    frf = result.item("frf")
    f = frf.arrays["frequency_hz"]
    x_rows = [i for i, r in enumerate(frf.meta["rows"]) if r["direction"] == "x"]
    im = frf.arrays["receptance_m_per_n"][x_rows].imag
    for o in s["ods"]:
        # the peak frequency falls between lines: linear interpolation of Im H
        # (the summary's frequency is rounded to 1 mHz, hence 1e-4 of the peak)
        expected = np.array([np.interp(o["frequency_hz"], f, row) for row in im])
        assert np.allclose(o["values"], expected, rtol=0.0, atol=1e-4 * np.abs(expected).max())
    ods = result.item("ods")
    assert ods.arrays["values_m_per_n"].shape == (f.size, 10)
    assert np.array_equal(ods.arrays["values_m_per_n"], im.T)
    assert ods.meta["peak_frequencies_hz"] == [o["frequency_hz"] for o in s["ods"]]
    # Free rail (constraint 1): the longitudinal series lies on f = c k / (2 pi)
    # (paper Fig. 11, branch II); beam axial motion is exactly a rod, the FE and
    # the soft supports shift it by < 0.1 %, so 1 % is asked.
    branches = {d["family"]: d for d in s["dispersion"]}
    lon = branches["longitudinal"]
    assert lon["number"][:3] == [1, 2, 3]
    k = np.array(lon["wavenumber_rad_per_m"])
    assert np.allclose(lon["frequency_hz"], C_STEEL_M_PER_S * k / (2 * np.pi), rtol=0.01)


def test_progress_is_reported_and_monotonic(free_rig_result):
    _, calls = free_rig_result
    fractions = [c[0] for c in calls]
    assert fractions[0] == 0.0 and fractions[-1] == 1.0
    assert all(b >= a for a, b in zip(fractions, fractions[1:]))
    phases = {c[1] for c in calls}
    assert {"assembling", "reduction", "impacts", "estimation"} <= phases


def test_should_stop_cancels():
    asked = []

    def stop():
        asked.append(1)
        return len(asked) >= 2  # stop at the second check (after the modal analysis)

    with pytest.raises(StudyCancelled):
        run_study(small_rig(fmax_hz=2000.0), should_stop=stop)


def test_vertical_hit_with_noise_and_loss_factor():
    # Constraint 3 (pads), a vertical hit, measurement noise and a loss factor:
    # the run must go through, the coherence must fall below 1 somewhere and
    # stay high at the driving-point peaks (SNR >> 1 at resonance).
    study = small_rig(
        model={"preset": "paper-rig", "constraint": 3, "element_length_m": 0.02, "loss_factor": 0.01},
        direction="z", fmax_hz=3000.0, noise_fraction=0.02, seed=5,
    )
    result = run_study(study)
    frf = result.item("frf")
    coh = frf.arrays["coherence"]
    rows = frf.meta["rows"]
    drive = next(i for i, r in enumerate(rows) if r["direction"] == "z" and r["position"] == 1)
    assert coh.min() < 0.999
    f = frf.arrays["frequency_hz"]
    for p in result.summary["peaks"]:
        i = int(np.argmin(np.abs(f - p["frequency_hz"])))
        assert coh[drive, i] > 0.95
    assert result.summary["damping"]["loss_factor"] == 0.01
