"""Rail wear from frictional work (paper Eq. 1) and the initial differential wear.

Eq. 1: ``w(x, y) = k W_f(x, y) = k sum_i tau_i(x, y) v_i(x, y) dt`` - the
frictional work density (J/m^2) accumulated at a rail surface point while it
crosses the contact patch, times the wear coefficient k (m^2/N = m^3/J), is
the wear depth (m). The transient kernel accumulates ``W_f`` on a rail grid
(:class:`railcorr.solvers.transient.WearGrid`) with FASTSIM's local traction
and slip; this module turns it into depths and removes the smooth trend.

Trend removal: the *initial differential wear* is what makes the profile
uneven at corrugation wavelengths. The smooth trend is taken as everything
longer than ``trend_wavelength_m`` (default 0.2 m, i.e. 2.5 times the longest
corrugation wavelength of 80 mm), obtained with a zero-phase 2nd-order
Butterworth low-pass over distance (``sosfiltfilt``, edges padded by odd
reflection, which continues a sloping trend instead of folding it); the differential wear is the wear minus that trend. A low-pass
rather than a polynomial fit keeps the slow variations over a sleeper span
(0.6 m) and the start-up of the run in the trend, where they belong.
"""

from __future__ import annotations

import numpy as np
from scipy.signal import butter, sosfiltfilt


def wear_depth_m(frictional_work_j_per_m2: np.ndarray, wear_coefficient_m2_per_n: float) -> np.ndarray:
    """Wear depth (m) from frictional work density (J/m^2), Eq. 1."""
    return wear_coefficient_m2_per_n * np.asarray(frictional_work_j_per_m2)


def smooth_trend(signal: np.ndarray, dx_m: float, trend_wavelength_m: float = 0.2) -> np.ndarray:
    """Zero-phase low-pass of ``signal`` sampled every ``dx_m``: its components longer than ``trend_wavelength_m``."""
    fs = 1.0 / dx_m  # samples per metre
    sos = butter(2, 1.0 / trend_wavelength_m, btype="low", fs=fs, output="sos")
    return sosfiltfilt(sos, signal, padtype="odd")


def differential_wear_m(wear_m: np.ndarray, dx_m: float, trend_wavelength_m: float = 0.2) -> np.ndarray:
    """Initial differential wear (m): wear minus its smooth trend (see the module docstring)."""
    return np.asarray(wear_m) - smooth_trend(np.asarray(wear_m), dx_m, trend_wavelength_m)
