"""FRF estimation from impact records: paper Eq. 2 (H1 estimator) and coherence.

Paper Eq. 2 writes the FRF at position i as the cross-spectrum of the
acceleration and the force over the force auto-spectrum, divided by
``(2 pi f)^2``. With ``e^{i w t}`` time dependence acceleration is
``(i w)^2 = -w^2`` times displacement, so

    receptance = accelerance / (i 2 pi f)^2 = -accelerance / (2 pi f)^2.

The printed Eq. 2 drops that minus sign; dividing by ``+(2 pi f)^2`` would flip
the sign of every receptance and hence of every ODS (Eq. 3). This module uses
the correct sign.

Estimator (Bendat & Piersol, *Random Data*, 4th ed. (2010), sections 9.1-9.2;
Ewins, *Modal Testing* (2000), section 3.9):

    H1(f) = sum_j conj(F_j) A_j / sum_j |F_j|^2,
    gamma^2(f) = |sum_j conj(F_j) A_j|^2 / (sum_j |F_j|^2 sum_j |A_j|^2),

over the impacts j, with ``F_j`` and ``A_j`` the DFTs of the windowed force and
acceleration of impact j (one record = one segment, as usual for impacts).

Windows (standard practice for impact testing, Ewins section 3.9.4;
Brandt, *Noise and Vibration Analysis* (2011), section 13.7):

- force window: 1 from the record start to the end of the pulse plus a
  margin, then a half-cosine taper to 0; it removes the noise on the force
  channel between impacts without touching the pulse.
- exponential window ``e^{-a t}`` on both channels, with ``a`` chosen so that
  the window ends at ``exp_end_fraction`` of its start value: the response
  then dies out within the record, so no leakage. Its known side effect is
  extra damping: the estimate equals the system's FRF at ``s = i w + a``
  instead of ``i w`` (every pole moves left by ``a``). It is returned as
  ``decay_rate_1_per_s`` so a comparison can apply the same shift
  (:meth:`railcorr.solvers.harmonic.ReducedSystem.receptance_at`).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

__all__ = ["FrfEstimate", "force_window", "exponential_window", "estimate_frf", "accelerance_to_receptance"]


@dataclass
class FrfEstimate:
    """An H1 estimate.

    Attributes:
        frequency_hz: (nf,) frequencies from the first non-zero bin up to fmax, Hz.
        accelerance: (r, nf) complex accelerance, (m/s^2)/N.
        receptance_m_per_n: (r, nf) complex receptance, m/N (correct sign, see module).
        coherence: (r, nf) ordinary coherence, - (1 for identical noise-free impacts).
        decay_rate_1_per_s: the exponential window's decay rate a, 1/s (0 = none).
        force_autospectrum_n2: (nf,) averaged |F|^2 of the windowed force DFT, N^2
            (unscaled DFT; only its shape matters: where the pulse has energy).
    """

    frequency_hz: np.ndarray
    accelerance: np.ndarray
    receptance_m_per_n: np.ndarray
    coherence: np.ndarray
    decay_rate_1_per_s: float
    force_autospectrum_n2: np.ndarray


def force_window(n: int, sample_rate_hz: float, open_until_s: float, taper_s: float) -> np.ndarray:
    """Force window: 1 on ``[0, open_until_s]``, half-cosine down to 0 over ``taper_s``, then 0."""
    t = np.arange(n) / sample_rate_hz
    w = np.ones(n)
    after = t > open_until_s
    if taper_s > 0.0:
        x = np.clip((t - open_until_s) / taper_s, 0.0, 1.0)
        w = np.where(after, 0.5 * (1.0 + np.cos(np.pi * x)), 1.0)
    else:
        w[after] = 0.0
    return w


def exponential_window(n: int, sample_rate_hz: float, end_fraction: float) -> tuple[np.ndarray, float]:
    """Exponential window ``e^{-a t}`` ending at ``end_fraction``; returns (window, a in 1/s)."""
    if not 0.0 < end_fraction <= 1.0:
        raise ValueError("end_fraction must be in (0, 1]")
    duration = n / sample_rate_hz
    a = -np.log(end_fraction) / duration
    t = np.arange(n) / sample_rate_hz
    return np.exp(-a * t), float(a)


def accelerance_to_receptance(accelerance: np.ndarray, frequency_hz: np.ndarray) -> np.ndarray:
    """Receptance (m/N) = accelerance / (i 2 pi f)^2 = -accelerance / (2 pi f)^2 (f > 0)."""
    w = 2.0 * np.pi * np.asarray(frequency_hz, dtype=float)
    return -np.asarray(accelerance) / w**2


def estimate_frf(
    force_n: np.ndarray,
    acceleration_m_per_s2: np.ndarray,
    sample_rate_hz: float,
    *,
    fmax_hz: float | None = None,
    exp_end_fraction: float | None = 0.01,
    force_window_s: float | None = None,
    force_taper_s: float | None = None,
) -> FrfEstimate:
    """H1 FRF and coherence from impact records (paper Eq. 2, sign corrected).

    Args:
        force_n: (impacts, n) force records, N.
        acceleration_m_per_s2: (impacts, r, n) or (impacts, n) accelerations, m/s^2.
        sample_rate_hz: sampling frequency, Hz.
        fmax_hz: highest frequency returned (default: Nyquist).
        exp_end_fraction: end value of the exponential window (None = no window).
        force_window_s: end of the flat part of the force window, s from the
            record start (None = no force window).
        force_taper_s: length of its cosine taper, s (default: 10 % of the flat part).
    """
    f = np.atleast_2d(np.asarray(force_n, dtype=float))
    a = np.asarray(acceleration_m_per_s2, dtype=float)
    if a.ndim == 2:
        a = a[:, None, :]
    n = f.shape[-1]
    w = np.ones(n)
    rate = 0.0
    if exp_end_fraction is not None:
        w, rate = exponential_window(n, sample_rate_hz, exp_end_fraction)
    wf = w.copy()
    if force_window_s is not None:
        taper = 0.1 * force_window_s if force_taper_s is None else force_taper_s
        wf = wf * force_window(n, sample_rate_hz, force_window_s, taper)
    F = np.fft.rfft(f * wf, axis=-1)  # (impacts, nf)
    A = np.fft.rfft(a * w, axis=-1)  # (impacts, r, nf)
    freq = np.fft.rfftfreq(n, 1.0 / sample_rate_hz)
    keep = freq > 0.0
    if fmax_hz is not None:
        keep &= freq <= fmax_hz * (1.0 + 1e-12)
    F = F[:, keep]
    A = A[:, :, keep]
    freq = freq[keep]
    sff = np.sum(np.abs(F) ** 2, axis=0)  # (nf,)
    sfa = np.sum(np.conj(F)[:, None, :] * A, axis=0)  # (r, nf)
    saa = np.sum(np.abs(A) ** 2, axis=0)
    h1 = sfa / sff[None, :]
    with np.errstate(invalid="ignore", divide="ignore"):
        coh = np.abs(sfa) ** 2 / (sff[None, :] * saa)
    coh = np.nan_to_num(coh, nan=0.0)
    return FrfEstimate(
        frequency_hz=freq,
        accelerance=h1,
        receptance_m_per_n=accelerance_to_receptance(h1, freq),
        coherence=np.clip(coh, 0.0, 1.0),
        decay_rate_1_per_s=rate,
        force_autospectrum_n2=sff / f.shape[0],
    )
