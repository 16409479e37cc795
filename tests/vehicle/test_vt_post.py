"""Band-pass, wavelength PSD, peaks, mode matching and the differential wear."""

import numpy as np
import pytest

from railcorr.post.corrugation import bandpass, dominant_peaks, fluctuation_rms, match_modes, wavelength_psd
from railcorr.post.wear import differential_wear_m, wear_depth_m

DX = 0.5e-3
X = np.arange(0.0, 1.1, DX)


def test_bandpass_passes_corrugation_and_rejects_the_rest():
    inside = np.sin(2 * np.pi * X / 0.04)
    long_wave = np.sin(2 * np.pi * X / 0.6)  # sleeper span
    short = np.sin(2 * np.pi * X / 0.005)
    out = bandpass(inside + long_wave + short + 3.0, DX)
    core = slice(800, -800)  # 0.4 m from the ends: past the filtfilt edge transients
    # 40 mm is mid-band (geometric centre of 20-80 mm); an order-4 Butterworth
    # applied forward and backward passes it with gain ~1 (within 2 %), and
    # attenuates 600 mm and 5 mm by far more than 40 dB, so the residual is
    # the in-band sine.
    assert np.max(np.abs(out[core] - inside[core])) < 0.02
    # Zero phase: the band-passed sine is not shifted (cross-correlation peak at lag 0).
    lag = np.argmax(np.correlate(out[core], inside[core], mode="full")) - (len(inside[core]) - 1)
    assert lag == 0
    # RMS of a unit sine is 1/sqrt(2).
    assert fluctuation_rms(inside, DX) == pytest.approx(1 / np.sqrt(2), rel=0.03)


def test_peaks_wavelength_and_eq5():
    sig = 2.0 * np.sin(2 * np.pi * X / 0.035) + np.sin(2 * np.pi * X / 0.055)
    lam, psd = wavelength_psd(bandpass(sig, DX), DX)
    v = 140 / 3.6
    peaks = dominant_peaks(lam, psd, v, count=2)
    # Resolution of one 1.1 m segment is 0.9 /m; with 4x zero padding the peak
    # lies within a quarter bin, about 0.3 % of 35 mm and 0.7 % of 55 mm.
    assert peaks[0]["wavelength_mm"] == pytest.approx(35.0, rel=0.01)
    assert peaks[1]["wavelength_mm"] == pytest.approx(55.0, rel=0.015)
    assert peaks[0]["psd"] > peaks[1]["psd"]
    assert peaks[0]["frequency_hz"] == pytest.approx(v / (peaks[0]["wavelength_mm"] / 1e3), rel=1e-12)


def test_mode_matching_picks_nearest_longitudinal():
    freqs = np.array([300.0, 1040.0, 1100.0, 1180.0])
    families = ["vertical", "longitudinal", "vertical", "longitudinal"]
    out = match_modes([{"frequency_hz": 1110.0}], freqs, families)
    assert out[0]["mode_frequency_hz"] == 1040.0  # 1100 Hz is nearer but vertical
    assert out[0]["family"] == "longitudinal"


def test_differential_wear_removes_the_trend():
    span = 0.2e-6 * np.sin(2 * np.pi * X / 0.6)
    trend = 1e-6 * (1 + 0.5 * X) + span
    ripple = 1e-8 * np.sin(2 * np.pi * X / 0.04)
    diff = differential_wear_m(trend + ripple, DX)
    core = slice(400, -400)
    # Forward-backward 2nd-order Butterworth low-pass, cut-off 1/0.2 m:
    # |H(k)|^2 = 1 / (1 + (k/kc)^4). The linear part stays in the trend, the
    # 0.6 m wave leaks by 1 - |H|^2 = 1.2 % and the 40 mm ripple keeps
    # 1 - |H|^2 = 99.84 %; the difference to that prediction is the
    # remaining edge transient (2e-10 m here, 2e-4 of the trend; bound 5e-10).
    kc = 1 / 0.2
    keep = lambda lam: 1 - 1 / (1 + ((1 / lam) / kc) ** 4)  # noqa: E731
    expected = keep(0.6) * span + keep(0.04) * ripple
    assert np.max(np.abs(diff[core] - expected[core])) < 5e-10
    assert wear_depth_m(np.array([2.0]), 1e-9)[0] == pytest.approx(2e-9)
