"""Simulated hammer (impact) test on a modally reduced structure.

A half-sine force pulse ``f(t) = F0 sin(pi (t - t0) / T)`` on ``[t0, t0 + T]``
(N, s) hits one point in one direction; the accelerations (m/s^2) at every
output of a :class:`~railcorr.solvers.harmonic.ReducedSystem` are recorded as
a data-acquisition system would: through an anti-aliasing low-pass filter and
sampled at ``sample_rate_hz`` (paper section 2.3.1: 51.2 kHz, five impacts).

Integration is exact, not a time-stepping scheme: the reduced system is
diagonal in its complex modes, ``p_k' = lambda_k p_k + b_k f(t)``, and for a
force that is linear between two instants the update
``p(t + h) = e^{lambda h} p(t) + b (alpha f(t) + beta f(t + h))`` has closed-form
``alpha, beta``. The pulse is resolved on a fine grid (``oversampling`` x the
sample rate, at least 16 points per pulse). The residual modes respond
quasi-statically, so they add ``R f''(t)`` to the acceleration (impulses at the
slope jumps of the pulse included).

Anti-aliasing: a real analyser filters before sampling; without it, the
response above the Nyquist frequency (the residual term, the pulse's
spectrum beyond 25.6 kHz) folds back and biases the FRF near fmax by several
percent. Here a linear-phase FIR low-pass (Kaiser window, passband to 0.4 fs,
stop band from 0.5 fs at -100 dB) filters the fine-grid signals. While the
force acts (and one filter length after) this is done numerically on the
fine grid; afterwards every complex mode decays freely, ``p_k(t) ~ e^{lambda_k t}``,
so the filter just multiplies it by the constant ``G_k = sum_j g_j e^{lambda_k j h}``
and the rest of the record is evaluated in closed form at the sample rate.
The same filter acts on force and acceleration, so it cancels in the FRF.

Hysteretic damping has no causal time-domain form; a reduced system with a
loss factor is refused here. Build it with ``loss_factor=0`` and an added
modal damping ratio ``eta / 2`` (equal damping at resonance), as the hammer
study does.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy import signal

from .harmonic import ReducedSystem

__all__ = ["ImpactRecords", "half_sine_pulse", "simulate_impact", "anti_alias_filter"]


@dataclass
class ImpactRecords:
    """Sampled signals of a series of impacts.

    Attributes:
        time_s: (n,) sample times from the start of each record, s.
        force_n: (impacts, n) measured force, N (positive along the input direction).
        acceleration_m_per_s2: (impacts, r, n) measured accelerations, m/s^2.
        sample_rate_hz: sampling frequency, Hz.
        pulse_start_s: time at which the pulse starts in every record, s.
        pulse_duration_s: pulse length T, s.
        peak_force_n: pulse peak F0, N.
        force_settled_s: time after which the noise-free recorded force is exactly
            zero (pulse end plus the anti-aliasing filter's half length), s; a
            force window may close from here on.
    """

    time_s: np.ndarray
    force_n: np.ndarray
    acceleration_m_per_s2: np.ndarray
    sample_rate_hz: float
    pulse_start_s: float
    pulse_duration_s: float
    peak_force_n: float
    force_settled_s: float = 0.0


def half_sine_pulse(t_s: np.ndarray, start_s: float, duration_s: float, peak_n: float) -> np.ndarray:
    """Half-sine force (N) at times ``t_s``; zero outside ``[start, start + duration]``."""
    tau = (np.asarray(t_s, dtype=float) - start_s) / duration_s
    inside = (tau >= 0.0) & (tau <= 1.0)
    return np.where(inside, peak_n * np.sin(np.pi * np.clip(tau, 0.0, 1.0)), 0.0)


def anti_alias_filter(sample_rate_hz: float, oversampling: int, attenuation_db: float = 100.0) -> np.ndarray:
    """Taps (odd length, symmetric, unit DC gain) of the anti-aliasing FIR at the fine rate.

    Pass band to 0.4 x ``sample_rate_hz``, stop band from the Nyquist
    frequency 0.5 x ``sample_rate_hz``, as in common analyser front ends.
    """
    fine_nyquist = 0.5 * sample_rate_hz * oversampling
    width = 0.1 * sample_rate_hz / fine_nyquist
    numtaps, beta = signal.kaiserord(attenuation_db, width)
    numtaps |= 1  # odd: a whole-sample delay, so zero phase after the shift
    taps = signal.firwin(numtaps, 0.45 * sample_rate_hz, window=("kaiser", beta), fs=2 * fine_nyquist)
    return taps / taps.sum()


def _step_coefficients(lam: np.ndarray, h: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Exact update of ``p' = lam p + f`` over a step h with f linear in the step."""
    x = lam * h
    em1 = np.expm1(x)
    e1 = em1 / lam  # integral of e^{lam (h - tau)} over the step
    small = np.abs(x) < 1e-4
    # (e^x - 1 - x) / x^2 without cancellation for tiny x: 1/2 + x/6 + x^2/24
    ratio = np.where(small, 0.5 + x / 6.0 + x * x / 24.0, (em1 - x) / np.where(small, 1.0, x * x))
    e2 = ratio * h  # integral of e^{lam (h - tau)} tau / h
    return np.exp(x), e1 - e2, e2


def simulate_impact(
    reduced: ReducedSystem,
    *,
    input_index: int = 0,
    pulse_duration_s: float = 5.0e-5,
    peak_force_n: float = 200.0,
    sample_rate_hz: float = 51200.0,
    record_duration_s: float = 0.32,
    impact_count: int = 5,
    noise_fraction: float = 0.0,
    seed: int = 0,
    pretrigger_s: float | None = None,
    oversampling: int = 16,
    residual: bool = True,
    chunk: int = 4096,
) -> ImpactRecords:
    """Force and acceleration records of ``impact_count`` identical impacts.

    Each record is ``record_duration_s`` long and starts at rest; the pulse
    starts after a pre-trigger (at least the filter's half length plus 16 samples). Measurement noise:
    independent white Gaussian noise on every channel and impact, of RMS
    ``noise_fraction`` times that channel's noise-free RMS over the record,
    drawn from ``numpy.random.default_rng(seed)``. Noise-free impacts are
    identical (the model is linear and time-invariant).

    Cost: the fine grid covers only the pulse and one filter length; the rest
    is a matrix product of (outputs x 2 modes) by (2 modes x samples), done in
    chunks of ``chunk`` samples to bound memory.
    """
    if reduced.loss_factor != 0.0:
        raise ValueError("simulate_impact: hysteretic damping is not causal; reduce with loss_factor=0 and add eta/2 as modal damping")
    fs = float(sample_rate_hz)
    h = 1.0 / fs
    n = int(round(record_duration_s * fs))
    # At least 16 fine steps per pulse keeps the piecewise-linear force within
    # 0.5 % of the half-sine and its spectral weighting within 0.1 % at fs / 5.
    p_fine = max(int(oversampling), int(np.ceil(16.0 / (pulse_duration_s * fs))))
    hf = h / p_fine
    taps = anti_alias_filter(fs, p_fine)
    half = (taps.size - 1) // 2
    # The zero-phase filter rings ahead of the pulse by half its length; the
    # pre-trigger must hold that ringing, or the record would cut off part of
    # the filtered force and response (and the FRF would no longer be exact).
    lead_s = (half + 1) * hf + 16 * h
    t0 = lead_s if pretrigger_s is None else max(float(pretrigger_s), lead_s)
    t0 = np.round(t0 / hf) * hf

    lam = reduced.poles_1_per_s
    b = reduced.right_n[:, input_index]
    La = reduced.accel_left
    D = reduced.feedthrough_1_per_kg[:, input_index]
    R = reduced.residual_m_per_n[:, input_index] if residual else np.zeros(La.shape[0])

    # Fine grid: pulse + one filter length on each side, rounded to whole samples.
    k_end = int(np.ceil((t0 + pulse_duration_s) / hf)) + 1
    n_window = min(n, int(np.ceil((k_end + half) / p_fine)) + 1)
    k_count = n_window * p_fine + half + 1
    t_fine = np.arange(k_count) * hf
    f_fine = half_sine_pulse(t_fine, t0, pulse_duration_s, peak_force_n)
    decay, alpha, beta = _step_coefficients(lam, hf)
    states = np.zeros((k_count, lam.size), dtype=complex)
    p = np.zeros(lam.size, dtype=complex)
    for k in range(k_count - 1):
        states[k] = p
        p = decay * p + b * (alpha * f_fine[k] + beta * f_fine[k + 1])
    states[-1] = p
    acc_fine = np.real(states @ La.T) + f_fine[:, None] * D[None, :]
    # Residual (quasi-static) modes: u = R f, so their acceleration is R f''.
    # The slope of the half-sine jumps at both ends, so f'' holds two impulses
    # besides the smooth part; the second difference of the fine samples is
    # the sampled form of f'' of the piecewise-linear force that also drives
    # the kept modes, impulses included (the same consistency as above).
    f2 = np.zeros_like(f_fine)
    f2[1:-1] = (f_fine[2:] - 2.0 * f_fine[1:-1] + f_fine[:-2]) / hf**2
    acc_fine += f2[:, None] * R[None, :]

    # Filter the fine window (zero before t = 0: the structure is at rest) and
    # keep every p_fine-th sample; the zero-phase output at sample i is the
    # convolution at fine index i * p_fine + half.
    idx = np.arange(n_window) * p_fine + half
    force = np.zeros(n)
    acc = np.zeros((La.shape[0], n))
    force[:n_window] = signal.fftconvolve(f_fine, taps)[idx]
    acc[:, :n_window] = signal.fftconvolve(acc_fine, taps[:, None], axes=0)[idx].T

    if n > n_window:
        # Free decay from the state at the first late sample: every complex
        # mode is multiplied by the filter's response to its own exponential.
        j = np.arange(-half, half + 1)
        gain = np.exp(np.outer(lam, j * hf)) @ taps
        p_late = states[n_window * p_fine]
        weights = La * (gain * p_late)[None, :]
        for start in range(n_window, n, chunk):
            stop = min(n, start + chunk)
            steps = np.arange(start - n_window, stop - n_window) * h
            acc[:, start:stop] = np.real(weights @ np.exp(np.outer(lam, steps)))

    rng = np.random.default_rng(seed)
    forces = np.repeat(force[None, :], impact_count, axis=0)
    accs = np.repeat(acc[None, :, :], impact_count, axis=0)
    if noise_fraction > 0.0:
        f_rms = np.sqrt(np.mean(force**2))
        a_rms = np.sqrt(np.mean(acc**2, axis=1))
        forces = forces + noise_fraction * f_rms * rng.standard_normal(forces.shape)
        accs = accs + noise_fraction * a_rms[None, :, None] * rng.standard_normal(accs.shape)
    return ImpactRecords(
        time_s=np.arange(n) * h,
        force_n=forces,
        acceleration_m_per_s2=accs,
        sample_rate_hz=fs,
        pulse_start_s=float(t0),
        pulse_duration_s=float(pulse_duration_s),
        peak_force_n=float(peak_force_n),
        force_settled_s=float(t0 + pulse_duration_s + (half + 1) * hf),
    )
