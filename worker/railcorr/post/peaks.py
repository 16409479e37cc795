"""Peak picking of FRF magnitudes, with the nearest mode of a modal analysis.

Peaks are local maxima of ``20 log10 |H|`` (dB re 1 m/N for a receptance) that
stand out by at least ``prominence_db`` from the surrounding curve
(:func:`scipy.signal.find_peaks` prominence, i.e. height above the higher of
the two valleys that separate it from higher peaks). A prominence in dB is
independent of the FRF's level, which is why it is used rather than a height.

The peak frequency is refined by a parabola through the three dB values
around the maximum (a standard interpolation for spectral peaks; error well
below one frequency line for peaks several lines wide).
"""

from __future__ import annotations

from dataclasses import dataclass, asdict
from typing import Sequence

import numpy as np
from scipy import signal

__all__ = ["Peak", "find_frf_peaks", "match_modes"]


@dataclass
class Peak:
    """One FRF peak.

    Attributes:
        frequency_hz: interpolated peak frequency, Hz.
        magnitude: |H| at the peak line (unit of the FRF, e.g. m/N).
        magnitude_db: 20 log10 of it (dB re 1 unit).
        prominence_db: prominence, dB.
        index: index of the frequency line of the maximum.
        mode_frequency_hz: frequency of the nearest mode, Hz (None without modes).
        mode_index: its index in the modal result (None without modes).
        family: its family label (None without modes or labels).
    """

    frequency_hz: float
    magnitude: float
    magnitude_db: float
    prominence_db: float
    index: int
    mode_frequency_hz: float | None = None
    mode_index: int | None = None
    family: str | None = None

    def as_dict(self) -> dict:
        return asdict(self)


def find_frf_peaks(
    frequency_hz: np.ndarray,
    frf: np.ndarray,
    *,
    prominence_db: float = 6.0,
    fmin_hz: float = 0.0,
    fmax_hz: float | None = None,
    mode_frequency_hz: np.ndarray | None = None,
    families: Sequence[str] | None = None,
) -> list[Peak]:
    """Peaks of ``|frf|`` (1D over ``frequency_hz``) in ``[fmin_hz, fmax_hz]``, ascending in frequency."""
    f = np.asarray(frequency_hz, dtype=float)
    mag = np.abs(np.asarray(frf))
    db = 20.0 * np.log10(np.maximum(mag, np.finfo(float).tiny))
    idx, props = signal.find_peaks(db, prominence=prominence_db)
    keep = f[idx] >= fmin_hz
    if fmax_hz is not None:
        keep &= f[idx] <= fmax_hz
    peaks = []
    for i, prom in zip(idx[keep], props["prominences"][keep]):
        freq = f[i]
        if 0 < i < f.size - 1:
            y0, y1, y2 = db[i - 1], db[i], db[i + 1]
            denom = y0 - 2.0 * y1 + y2
            if denom < 0.0:
                shift = 0.5 * (y0 - y2) / denom  # in lines, within (-0.5, 0.5)
                freq = f[i] + shift * (f[i + 1] - f[i - 1]) / 2.0
        peaks.append(Peak(float(freq), float(mag[i]), float(db[i]), float(prom), int(i)))
    if mode_frequency_hz is not None:
        match_modes(peaks, mode_frequency_hz, families)
    return peaks


def match_modes(peaks: list[Peak], mode_frequency_hz: np.ndarray, families: Sequence[str] | None = None) -> list[Peak]:
    """Attach to each peak the mode nearest in frequency (and its family); in place."""
    modes = np.asarray(mode_frequency_hz, dtype=float)
    if modes.size == 0:
        return peaks
    for p in peaks:
        j = int(np.argmin(np.abs(modes - p.frequency_hz)))
        p.mode_frequency_hz = float(modes[j])
        p.mode_index = j
        p.family = None if families is None else str(families[j])
    return peaks
