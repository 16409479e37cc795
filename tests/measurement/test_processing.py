"""Processing checks: impact screening, the exponential window's damping
correction on a single-degree-of-freedom system, the mapping's signs, MAC /
FRAC / paired peaks, and bounded memory when streaming a UFF file."""

from __future__ import annotations

import numpy as np
import pytest

from railcorr.measurement.processing import process_test
from railcorr.measurement.readers import read_test
from railcorr.measurement.uff_io import write_time_uff
from railcorr.post.correlation import frac, mac, mac_matrix, pair_peaks
from railcorr.post.frf import estimate_frf
from railcorr.schema import MeasurementStudy


def sdof_test(f0_hz=200.0, zeta=0.01, m_kg=2.0, fs=2048.0, n=4096, impacts=3, noise=0.0, seed=0):
    """Force impulses and the exact accelerations of a mass-spring-damper.

    The response is the inverse DFT of A(w) F(w) with the SDOF accelerance
    A = -w^2 / (k - m w^2 + i c w); the record (2 s) is long enough for the
    response to decay to e^-25 of its start, so the circular convolution is
    the linear one to round-off.
    """
    rng = np.random.default_rng(seed)
    k = m_kg * (2 * np.pi * f0_hz) ** 2
    c = 2 * zeta * np.sqrt(k * m_kg)
    w = 2 * np.pi * np.fft.rfftfreq(n, 1 / fs)
    accel = -(w**2) / (k - m_kg * w**2 + 1j * c * w)
    force = np.zeros((impacts, n))
    force[:, 40] = 300.0
    force[:, 41] = 150.0
    force[:, 39] = 150.0
    acc = np.fft.irfft(accel[None, :] * np.fft.rfft(force, axis=-1), n=n, axis=-1)
    acc = acc + noise * np.std(acc) * rng.standard_normal(acc.shape)
    return force, acc[:, None, :], fs


def _process(tmp_path, force, acc, fs, **options):
    path = write_time_uff(tmp_path / "t.uff", force, acc, fs, [{"position": 1, "direction": "x"}], {"position": 1, "direction": "x"})
    study = MeasurementStudy(files=[str(path)], **options)
    return process_test(read_test([path]), study)


def test_damping_correction_of_the_exponential_window(tmp_path):
    zeta = 0.01
    force, acc, fs = sdof_test(zeta=zeta)
    res = _process(tmp_path, force, acc, fs, fmax_hz=800.0, exponential_end_fraction=0.01)
    (peak,) = [p for p in res.summary["peaks"] if abs(p["frequency_hz"] - 200.0) < 5.0]
    a = res.summary["windows"]["decay_rate_1_per_s"]
    assert a == pytest.approx(-np.log(0.01) / 2.0)
    # the window adds a / w = 0.0018 to the apparent damping ...
    assert peak["damping_ratio_measured"] == pytest.approx(zeta + a / (2 * np.pi * 200.0), rel=0.03)
    # ... which the correction removes; half-power bandwidth over 8 lines
    # with linear interpolation: a few per cent.
    assert peak["damping_ratio"] == pytest.approx(zeta, rel=0.03)
    assert peak["frequency_hz"] == pytest.approx(200.0 * np.sqrt(1 - zeta**2), abs=0.1)


def test_double_hit_and_overload_are_left_out(tmp_path):
    force, acc, fs = sdof_test(noise=0.01, impacts=4)
    force[1, 140] = 200.0  # a bounce 49 ms after the hit
    acc[2, 0, 45:50] = np.max(np.abs(acc[2, 0]))  # a clipped stretch
    res = _process(tmp_path, force, acc, fs, fmax_hz=800.0)
    s = res.summary
    assert s["impacts_used"] == [1, 4]
    reasons = {r["impact"]: " ".join(r["reasons"]) for r in s["impacts_left_out"]}
    assert "double hit" in reasons[2] and "overload" in reasons[3]
    table = res.item("impacts").meta["rows"]
    assert [r["used"] for r in table] == [True, False, False, True]
    # the averages are those of the clean impacts only
    frf = res.item("frf")
    end = frf.meta["force_window_s"]
    ref = estimate_frf(force[[0, 3]], acc[[0, 3]], fs, fmax_hz=800.0, exp_end_fraction=0.01,
                       force_window_s=end, force_taper_s=0.1 * end)
    np.testing.assert_allclose(frf.arrays["receptance_m_per_n"][0], ref.receptance_m_per_n[0], rtol=1e-6)


def test_negative_direction_code_flips_the_sign(tmp_path):
    import dataclasses

    force, acc, fs = sdof_test()
    path = write_time_uff(tmp_path / "t.uff", force, acc, fs, [{"position": 1, "direction": "x"}], {"position": 1, "direction": "x"})
    rec = read_test([path])
    flipped = dataclasses.replace(rec, acceleration_m_per_s2=-rec.acceleration_m_per_s2,
                                  channels=[dataclasses.replace(rec.channels[0], direction=-1)])
    study = MeasurementStudy(files=[str(path)], fmax_hz=800.0)
    a = process_test(rec, study).item("frf").arrays["receptance_m_per_n"]
    b = process_test(flipped, study).item("frf").arrays["receptance_m_per_n"]
    np.testing.assert_allclose(a, b)
    # above resonance the SDOF receptance 1 / (k - m w^2) is negative (the
    # sign convention of post/frf.py; Eq. 2 as printed would make it positive)
    f = process_test(rec, study).item("frf").arrays["frequency_hz"]
    line = np.argmin(np.abs(f - 700.0))
    w, w0 = 2 * np.pi * f[line], 2 * np.pi * 200.0
    # damping (1 %) and the exponential window change it by far less than 1 %
    assert a[0, line].real == pytest.approx(1.0 / (2.0 * (w0**2 - w**2)), rel=0.01)


def test_unmapped_channel_is_an_error(tmp_path):
    from railcorr.measurement.records import MeasurementError

    force, acc, fs = sdof_test()
    path = write_time_uff(tmp_path / "t.uff", force, acc, fs, [{"position": 12, "direction": "x"}], {"position": 1, "direction": "x"})
    with pytest.raises(MeasurementError) as exc:
        process_test(read_test([path]), MeasurementStudy(files=[str(path)]))
    assert exc.value.field == "mapping" and "node 12" in exc.value.where


def test_mac_frac_and_pairs():
    a = np.array([1.0, 2.0, -1.0])
    assert mac(a, -3.0 * a) == pytest.approx(1.0)
    assert mac(a, np.array([2.0, -1.0, 0.0])) == pytest.approx(0.0)
    assert mac((1 + 2j) * a, a) == pytest.approx(1.0)
    m = mac_matrix(np.eye(3), np.eye(3))
    np.testing.assert_allclose(m, np.eye(3))
    h = np.exp(1j * np.linspace(0, 3, 50))[None, :] / (1 + np.linspace(0, 1, 50))
    assert frac(h, (0.5 - 0.2j) * h)[0] == pytest.approx(1.0)
    assert frac(h, np.conj(h))[0] < 0.5
    pairs = pair_peaks([100.0, 207.0, 900.0], [98.0, 200.0, 210.0, 400.0])
    assert [p["simulated_hz"] for p in pairs] == [98.0, 210.0, None]
    assert pairs[0]["difference_hz"] == pytest.approx(-2.0)


def test_streaming_reader_memory_is_bounded(simulated_test):
    """Peak allocation while reading stays below the file's text size.

    The 3.9 MB ASCII file decodes to 3 x 31 x 2048 float64 = 1.5 MB; pyuff's
    own reader holds the whole text (3.9 MB) plus the decoded sets. The
    streamed reader never holds more than one dataset's text.
    """
    import tracemalloc

    from pyuff.datasets import dataset_58  # noqa: F401  (imports are not the reader's memory)

    path = simulated_test["uff"]
    size = path.stat().st_size
    tracemalloc.start()
    rec = read_test([path])
    _, peak = tracemalloc.get_traced_memory()
    tracemalloc.stop()
    decoded = rec.force_n.nbytes + rec.acceleration_m_per_s2.nbytes
    # the records as read plus the assembled arrays (two copies of the
    # decoded samples) and one dataset's text; below the text size alone
    assert peak < 2.5 * decoded
    assert peak < 0.9 * size
