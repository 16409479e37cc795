"""Corrugation post-processing over distance: band-pass, wavelength PSD, peaks, modes.

* Band-pass: zero-phase Butterworth (``scipy.signal.butter`` + ``sosfiltfilt``)
  over distance, pass band 20-80 mm wavelength (short pitch corrugation,
  paper section 1 and Fig. 7). Order 4 (forward-backward, so an effective 8th
  order magnitude with no phase shift between forces and wear).
* PSD over wavelength: Welch's method (Hann window, 50 % overlap) on the
  uniformly resampled signal; spatial frequency in cycles/m, converted to
  wavelength ``lambda = 1 / k``. PSD unit: signal unit^2 per (cycle/m).
* Peaks: local maxima of the PSD inside the band (``scipy.signal.find_peaks``)
  ranked by PSD; each carries wavelength, PSD and the frequency ``f = v /
  lambda`` (paper Eq. 5).
* Mode matching: each peak frequency is matched to the nearest mode of the
  family "longitudinal" of the same track's modal analysis.
"""

from __future__ import annotations

from typing import Any, Sequence

import numpy as np
from scipy.signal import butter, find_peaks, sosfiltfilt, welch

#: Short pitch corrugation band, m (paper: 20-80 mm).
BAND_M = (0.020, 0.080)


def resample_uniform(x_m: np.ndarray, values: np.ndarray, dx_m: float, x_start_m: float | None = None,
                     x_end_m: float | None = None) -> tuple[np.ndarray, np.ndarray]:
    """Linear resampling of ``values(x_m)`` (x increasing) onto a uniform grid of step ``dx_m``."""
    lo = x_m[0] if x_start_m is None else x_start_m
    hi = x_m[-1] if x_end_m is None else x_end_m
    grid = lo + dx_m * np.arange(int(np.floor((hi - lo) / dx_m)) + 1)
    return grid, np.interp(grid, x_m, values)


def bandpass(signal: np.ndarray, dx_m: float, band_m: tuple[float, float] = BAND_M, order: int = 4) -> np.ndarray:
    """Zero-phase band-pass over distance keeping wavelengths in ``band_m`` (m)."""
    fs = 1.0 / dx_m
    sos = butter(order, [1.0 / band_m[1], 1.0 / band_m[0]], btype="band", fs=fs, output="sos")
    return sosfiltfilt(sos, np.asarray(signal, dtype=float))


def fluctuation_rms(signal: np.ndarray, dx_m: float, band_m: tuple[float, float] = BAND_M) -> float:
    """RMS of the band-passed signal (the 'fluctuation' of paper section 5)."""
    return float(np.sqrt(np.mean(bandpass(signal, dx_m, band_m) ** 2)))


def wavelength_psd(signal: np.ndarray, dx_m: float, segment_m: float | None = None,
                   zero_pad: int = 4) -> tuple[np.ndarray, np.ndarray]:
    """Welch PSD over spatial frequency; returns ``(wavelength_m, psd)`` without the zero frequency.

    ``segment_m`` sets the resolution, 1/segment_m cycles/m; the default (None)
    is one Hann-windowed segment over the whole signal, because a single wheel
    passage of about a metre is short: 1.1 m gives 0.9 /m, i.e. 35 Hz at
    140 km/h, enough to tell neighbouring longitudinal modes (about 120 Hz
    apart) from each other. ``zero_pad`` interpolates the spectrum (FFT length
    ``zero_pad`` times the segment) so peaks are located between the bins; it
    does not add resolution.
    """
    n = len(signal)
    nper = n if segment_m is None else min(n, max(8, int(round(segment_m / dx_m))))
    nfft = int(2 ** np.ceil(np.log2(zero_pad * nper)))
    k, psd = welch(np.asarray(signal, dtype=float) - np.mean(signal), fs=1.0 / dx_m, nperseg=nper,
                   noverlap=nper // 2, nfft=nfft, window="hann", detrend="constant")
    keep = k > 0
    return 1.0 / k[keep], psd[keep]


def dominant_peaks(wavelength_m: np.ndarray, psd: np.ndarray, speed_m_per_s: float, count: int = 4,
                   band_m: tuple[float, float] = BAND_M) -> list[dict[str, float]]:
    """Up to ``count`` PSD maxima inside the band, strongest first, with ``f = v / lambda``."""
    inside = (wavelength_m >= band_m[0]) & (wavelength_m <= band_m[1])
    idx = np.flatnonzero(inside)
    if idx.size == 0:
        return []
    sub = psd[idx]
    peaks, _ = find_peaks(sub)
    if peaks.size == 0:
        peaks = np.array([int(np.argmax(sub))])
    # Ignore maxima that are only numerical dust (below 1e-6 of the strongest).
    order = peaks[np.argsort(sub[peaks])[::-1]]
    order = [p for p in order if sub[p] >= 1e-6 * sub[order[0]]][:count]
    out = []
    for p in order:
        lam = float(wavelength_m[idx[p]])
        out.append({"wavelength_mm": 1e3 * lam, "frequency_hz": speed_m_per_s / lam, "psd": float(sub[p])})
    return out


def match_modes(peaks: Sequence[dict[str, Any]], mode_frequency_hz: np.ndarray, families: Sequence[str],
                family: str = "longitudinal", tolerance_hz: float | None = None) -> list[dict[str, Any]]:
    """Nearest mode of ``family`` for each peak.

    Rows ``{peak_frequency_hz, mode_frequency_hz, family, difference_percent}``
    and, with ``tolerance_hz`` (e.g. the spectral resolution v / L of the
    record), ``within_resolution``: whether the two can be told apart at all.
    """
    freqs = np.asarray(mode_frequency_hz, dtype=float)
    chosen = np.array([fam == family for fam in families], dtype=bool)
    out = []
    for peak in peaks:
        f = float(peak["frequency_hz"])
        if not chosen.any():
            row = {"peak_frequency_hz": f, "mode_frequency_hz": None, "family": None, "difference_percent": None}
            if tolerance_hz is not None:
                row["within_resolution"] = False
            out.append(row)
            continue
        cand = freqs[chosen]
        j = int(np.argmin(np.abs(cand - f)))
        row = {
            "peak_frequency_hz": f,
            "mode_frequency_hz": float(cand[j]),
            "family": family,
            "difference_percent": 100.0 * (f - cand[j]) / cand[j],
        }
        if tolerance_hz is not None:
            row["within_resolution"] = bool(abs(f - cand[j]) <= tolerance_hz)
        out.append(row)
    return out


def signal_summary(signal: np.ndarray, dx_m: float, speed_m_per_s: float, mean_key: str = "mean_n",
                   rms_key: str = "fluctuation_rms_n") -> dict[str, Any]:
    """Mean, fluctuation RMS and dominant peaks of one signal (summary block of issue 3)."""
    lam, psd = wavelength_psd(bandpass(signal, dx_m), dx_m)
    out: dict[str, Any] = {}
    if mean_key:
        out[mean_key] = float(np.mean(signal))
    out[rms_key] = fluctuation_rms(signal, dx_m)
    out["peaks"] = dominant_peaks(lam, psd, speed_m_per_s)
    return out
