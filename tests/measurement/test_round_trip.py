"""The round trip of issue 12: simulate -> UFF 58 time data -> import -> fit.

A rig hammer test is simulated with a custom longitudinal constraint
(30 MN/m, 300 N s/m per fastening) and 2 % noise, written as UFF 58 time
records by ``railcorr run``, imported by ``railcorr import``, and the fit
starts 50 % off on both values (stiffness x 1.5, damping x 0.5).
"""

from __future__ import annotations

import json

import numpy as np
import pytest

from railcorr.results import read_item
from railcorr.schema import parse_study
from railcorr.studies import run_study

from _meas_common import HAMMER, RIG_MODEL, TRUE_DAMPING_NS_PER_M, TRUE_STIFFNESS_N_PER_M

STIFF = "model.custom_constraint.longitudinal_stiffness_n_per_m"
DAMP = "model.custom_constraint.longitudinal_damping_ns_per_m"


@pytest.fixture(scope="module")
def fit_result(simulated_test):
    model = json.loads(json.dumps(RIG_MODEL))
    model["custom_constraint"]["longitudinal_stiffness_n_per_m"] = 1.5 * TRUE_STIFFNESS_N_PER_M
    model["custom_constraint"]["longitudinal_damping_ns_per_m"] = 0.5 * TRUE_DAMPING_NS_PER_M
    spec = {
        "kind": "fit",
        "measurement": {"path": str(simulated_test["imported"])},
        "model": model,
        "direction": "x",
        "band_hz": [300.0, 2500.0],
        "parameters": [
            {"path": STIFF, "bounds": [1.0e6, 1.0e9]},
            {"path": DAMP, "bounds": [1.0, 1.0e4]},
        ],
    }
    phases = []
    result = run_study(parse_study(spec), progress=lambda f, p: phases.append(p))
    return result, phases


def test_time_uff_holds_every_impact_and_response(simulated_test):
    import pyuff

    sets = pyuff.UFF(str(simulated_test["uff"])).read_sets()
    # 3 impacts x (1 force + 10 positions x 3 directions)
    assert len(sets) == 3 * 31
    forces = [s for s in sets if s["ordinate_spec_data_type"] == 13]
    assert len(forces) == 3 and all(s["rsp_node"] == 1 and s["rsp_dir"] == 1 for s in forces)
    assert {s["func_type"] for s in sets} == {1}
    frf = read_item(simulated_test["run"], "frf")
    # the same node / direction numbering as the FRF rows
    codes = {"x": 1, "y": 2, "z": 3}
    first = [(s["rsp_node"], s["rsp_dir"]) for s in sets[1:31]]
    assert first == [(r["position"], codes[r["direction"]]) for r in frf.meta["rows"]]


def test_imported_frf_equals_the_simulated_estimate(simulated_test):
    sim = read_item(simulated_test["run"], "frf")
    meas = read_item(simulated_test["imported"], "frf")
    assert meas.type == "frf" and meas.meta["reference"]["position"] == 1
    np.testing.assert_allclose(meas.arrays["frequency_hz"][: sim.arrays["frequency_hz"].size], sim.arrays["frequency_hz"], rtol=1e-12)
    f = sim.arrays["frequency_hz"]
    band = (f > 300) & (f < 2500)
    # Driving point: the same records and the same exponential window; only
    # the force window differs (the import closes it a few ms after the
    # pulse, the simulation knows the exact pulse end). Where the coherence
    # is high the estimates agree to the noise level (2 % of the RMS).
    h_sim = sim.arrays["receptance_m_per_n"][0, band]
    # the import goes to 0.4 x the sample rate, the simulation to its fmax
    h_meas = meas.arrays["receptance_m_per_n"][0, : f.size][band]
    good = sim.arrays["coherence"][0, band] > 0.99
    rel = np.abs(h_meas[good] - h_sim[good]) / np.abs(h_sim[good])
    assert np.median(rel) < 0.01


def test_fit_recovers_stiffness_and_damping(fit_result):
    result, phases = fit_result
    s = result.summary
    by_path = {p["path"]: p for p in s["parameters"]}
    k, c = by_path[STIFF], by_path[DAMP]
    assert k["initial"] == pytest.approx(1.5 * TRUE_STIFFNESS_N_PER_M)
    assert c["initial"] == pytest.approx(0.5 * TRUE_DAMPING_NS_PER_M)
    # Issue 12's acceptance: stiffness within 2 %, damping within 10 %.
    assert abs(k["value"] / TRUE_STIFFNESS_N_PER_M - 1) < 0.02
    assert abs(c["value"] / TRUE_DAMPING_NS_PER_M - 1) < 0.10
    # The standard errors cover the truth: within 3 standard errors (99.7 %
    # for a normal estimate; two parameters, so 2 sigma would fail one run in
    # ten by chance alone).
    assert abs(k["value"] - TRUE_STIFFNESS_N_PER_M) <= 3 * k["std_error"]
    assert abs(c["value"] - TRUE_DAMPING_NS_PER_M) <= 3 * c["std_error"]
    assert 0 < k["std_error"] < 0.02 * TRUE_STIFFNESS_N_PER_M
    assert s["cost_final"] < 0.1 * s["cost_initial"]
    assert s["iterations"] >= 1 and s["evaluations"] > s["iterations"]
    # the damping column of the Jacobian reuses the modes and the LU of K
    assert s["reused_factorisations"] >= 1
    corr = np.array(s["correlation"])
    assert corr.shape == (2, 2) and np.allclose(np.diag(corr), 1.0) and abs(corr[0, 1]) < 1
    assert any(p.startswith("iteration 1") for p in phases)


def test_fit_items_and_comparison(fit_result):
    result, _ = fit_result
    item = result.item("fit_frf")
    assert item.type == "frf"
    meas = item.arrays["receptance_m_per_n"]
    before = item.arrays["receptance_initial_m_per_n"]
    after = item.arrays["receptance_fitted_m_per_n"]
    assert meas.shape == before.shape == after.shape == (10, item.arrays["frequency_hz"].size)
    err_before = np.median(np.abs(np.log(np.abs(before / meas))))
    err_after = np.median(np.abs(np.log(np.abs(after / meas))))
    assert err_after < 0.2 * err_before
    comp = result.summary["comparison"]
    assert min(comp["frac_fitted"]) > 0.99 > max(comp["frac_initial"])
    # the longitudinal rail mode near 2 kHz: measured ODS and fitted mode shape agree
    pairs = [p for p in comp["paired_peaks"] if p["simulated_hz"] is not None]
    assert pairs and max(p.get("paired_mac", 0) for p in pairs) > 0.99
    history = result.item("fit_history").meta["rows"]
    assert history[0]["cost"] == pytest.approx(result.summary["cost_initial"])


def test_measurement_summary(simulated_test):
    s = json.loads((simulated_test["imported"] / "summary.json").read_text())
    assert s["kind"] == "measurement" and s["impacts_used"] == [1, 2, 3] and s["impacts_left_out"] == []
    assert s["sample_rate_hz"] == HAMMER["sample_rate_hz"]
    assert s["excitation"] == {"position": 1, "direction": "x", "x_m": 0.0, "node": 1, "node_direction": 1}
    assert s["peaks"], "the longitudinal peaks must be found"
    sim = json.loads((simulated_test["run"] / "summary.json").read_text())
    # the 2 kHz longitudinal rail peak is at the same frequency in both
    f_sim = min((p["frequency_hz"] for p in sim["peaks"]), key=lambda f: abs(f - 2006))
    f_meas = min((p["frequency_hz"] for p in s["peaks"]), key=lambda f: abs(f - 2006))
    assert f_meas == pytest.approx(f_sim, abs=0.5)
