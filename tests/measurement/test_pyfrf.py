"""Our H1, H2 and coherence against pyFRF (the test extra's reference estimator).

pyFRF (ladisk/pyFRF) computes the same estimators from the same time data:
H1 = S_fa / S_ff, H2 = S_aa / S_af, coherence, and converts accelerance to
receptance by (-i / w)^2, the sign convention of post/frf.py. Both are given
the windowed records (our force and exponential windows applied first, pyFRF
without windows), one segment per impact, so they must agree to round-off.
"""

from __future__ import annotations

import numpy as np
import pyFRF

from railcorr.measurement.readers import read_test
from railcorr.post.frf import exponential_window, force_window
from railcorr.results import read_item


def test_h1_h2_coherence_equal_pyfrf(simulated_test):
    records = read_test([simulated_test["uff"]])
    meas = read_item(simulated_test["imported"], "frf")
    fs = records.sample_rate_hz
    assert fs == int(fs)  # pyFRF takes an integer rate; the UFF interval reads back as 8192 Hz exactly
    n = records.sample_count
    w, rate = exponential_window(n, fs, 0.01)
    assert rate == meas.meta["decay_rate_1_per_s"]
    end = meas.meta["force_window_s"]
    wf = w * force_window(n, fs, end, 0.1 * end)
    exc = (records.force_n * wf)[:, None, :]  # (impacts, 1 excitation, n)
    resp = records.acceleration_m_per_s2 * w  # (impacts, responses, n)
    ref = pyFRF.FRF(int(fs), exc=exc, resp=resp, exc_type="f", resp_type="a", window="none")
    f_ref = ref.get_f_axis()
    h1_ref = ref.get_FRF("H1", "receptance")[:, 0, :]
    h2_ref = ref.get_FRF("H2", "receptance")[:, 0, :]
    coh_ref = ref.get_coherence()

    freq = meas.arrays["frequency_hz"]
    lines = np.searchsorted(f_ref, freq)
    np.testing.assert_allclose(f_ref[lines], freq, rtol=1e-12)
    # The imported item's rows are sorted by axis and position; the records
    # are in file order (position-major within each axis here): map them.
    codes = {"x": 1, "y": 2, "z": 3}
    order = [next(j for j, ch in enumerate(records.channels)
                  if ch.node == r["position"] and ch.direction == codes[r["direction"]]) for r in meas.meta["rows"]]
    h1 = meas.arrays["receptance_m_per_n"]
    h2 = meas.arrays["receptance_h2_m_per_n"]
    coh = meas.arrays["coherence"]
    scale = np.abs(h1_ref[order][:, lines]).max(axis=1, keepdims=True)
    # round-off of two FFT implementations on the same data
    assert np.max(np.abs(h1 - h1_ref[order][:, lines]) / scale) < 1e-9
    assert np.max(np.abs(coh - coh_ref[order][:, lines])) < 1e-9
    good = coh > 1e-6  # H2 = H1 / coherence is undefined where nothing was measured
    assert np.max(np.abs(h2[good] - h2_ref[order][:, lines][good]) / np.broadcast_to(scale, h2.shape)[good]) < 1e-6
