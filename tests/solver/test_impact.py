"""Simulated hammer test (railcorr.solvers.impact) and the key check of issue 2:
the FRF estimated from the simulated impact by paper Eq. 2 equals the
modal-superposition FRF."""

from __future__ import annotations

import numpy as np
import pytest
import scipy.sparse as sp
import scipy.sparse.linalg as spla

from railcorr.post.frf import estimate_frf
from railcorr.solvers.harmonic import reduce_system
from railcorr.solvers.impact import anti_alias_filter, half_sine_pulse, simulate_impact
from test_harmonic import chain, operators


def reduced_chain(modes=20, zeta=0.005, residual=True, loss_factor=0.0):
    K, M, C, fn, phi = chain()
    Bo, Bi = operators(30, [0, 5, 29], [29])
    red = reduce_system(
        fn[:modes], phi[:, :modes], Bo, Bi, K=K, M=M, C=C,
        modal_damping_ratio=zeta, residual=residual, loss_factor=loss_factor,
    )
    return red, (K, M, C, Bo, Bi)


def test_time_response_matches_frequency_domain_convolution():
    # A heavily damped case decays within the record, so the response to the
    # recorded (band-limited) force can also be computed by FFT convolution
    # with the modal FRF on a long zero-padded grid. The exact-recursion +
    # closed-form-decay simulation must agree to the accuracy of the fine
    # piecewise-linear force (measured ~5e-6 of the peak; 1e-4 allowed).
    red, _ = reduced_chain(zeta=0.05, residual=False)
    rec = simulate_impact(red, record_duration_s=0.5, impact_count=1, residual=False)
    f = rec.force_n[0]
    pad = 2**18
    freq = np.fft.rfftfreq(pad, 1.0 / rec.sample_rate_hz)
    s = 2j * np.pi * freq
    H = red.receptance_at(s, residual=False)[:, 0, :]
    ref = np.fft.irfft(s**2 * H * np.fft.rfft(f, pad), pad)[:, : f.size]
    a = rec.acceleration_m_per_s2[0]
    assert np.max(np.abs(a - ref)) / np.max(np.abs(ref)) < 1e-4


def test_pulse_and_filter():
    t = np.linspace(0, 1e-4, 101)
    p = half_sine_pulse(t, 2e-5, 5e-5, 300.0)
    assert p.max() == pytest.approx(300.0, rel=1e-3)
    assert p[t < 2e-5].max() == 0.0 and p[t > 7e-5 + 1e-12].max() == 0.0
    taps = anti_alias_filter(51200.0, 16)
    # unit DC gain and at least 100 dB down at the Nyquist frequency of the record
    w, h = __import__("scipy.signal", fromlist=["freqz"]).freqz(taps, worN=[0.0, 25600.0, 10000.0], fs=51200.0 * 16)
    assert abs(h[0]) == pytest.approx(1.0, abs=1e-12)
    assert 20 * np.log10(abs(h[1])) < -95.0
    assert abs(abs(h[2]) - 1.0) < 1e-4  # flat pass band at 10 kHz


@pytest.mark.parametrize("residual", [False, True])
def test_impact_frf_equals_modal_frf(residual):
    # Key check: 5 noise-free impacts, 0.32 s records at 51.2 kHz, exponential
    # window to 1 %. The estimate must equal the modal FRF seen through the
    # same window (H(s) s^2/(i w)^2 at s = i w + a, see post/frf.py). What
    # remains is the leakage of the 1 % left at the record end (measured
    # 6e-3 of the peak in 20-100 Hz, 7e-4 in 100 Hz-1 kHz, <1e-6 above) and
    # the piecewise-linear force (<1e-3 at fs/5): 1 % of the FRF's peak over
    # 20 Hz-10 kHz, where the 50 us half-sine has energy (its first zero is
    # at 30 kHz), is asked.
    red, _ = reduced_chain(residual=residual)
    rec = simulate_impact(red, impact_count=5, residual=residual)
    est = estimate_frf(rec.force_n, rec.acceleration_m_per_s2, rec.sample_rate_hz, fmax_hz=10000.0, exp_end_fraction=0.01)
    expected = red.windowed_receptance(est.frequency_hz, est.decay_rate_1_per_s, residual=residual)[:, 0, :]
    band = est.frequency_hz >= 20.0
    err = np.abs(est.receptance_m_per_n - expected)[:, band] / np.abs(expected[:, band]).max(axis=1, keepdims=True)
    assert err.max() < 0.01
    assert np.all(est.coherence[:, band] > 1 - 1e-9)  # identical impacts, no noise


def test_impact_frf_against_direct_solve_of_the_full_system():
    # The impact FRF of the reduced model (20 of 30 modes + residual) against
    # (K + s C + s^2 M) u = f solved for all dofs at the windowed s = i w + a,
    # up to 500 Hz (well below the first dropped mode at 1.9 kHz). The
    # truncation error with the residual term is about 1e-3 of the peak
    # (test_harmonic), the estimate's own error 6e-3 at the lowest lines:
    # 2 % is asked.
    red, (K, M, C, Bo, Bi) = reduced_chain()
    rec = simulate_impact(red, impact_count=1)
    est = estimate_frf(rec.force_n, rec.acceleration_m_per_s2, rec.sample_rate_hz, fmax_hz=500.0)
    f = est.frequency_hz[est.frequency_hz >= 20.0][::8]
    a = est.decay_rate_1_per_s
    # The modal damping ratio of the reduced model, added to the full model as
    # C_modal = M Phi diag(2 zeta w) Phi^T M over every mode.
    _, _, _, fn, phi = chain()
    w = 2 * np.pi * fn
    c_modal = M @ phi @ np.diag(2 * 0.005 * w) @ phi.T @ M
    C_full = sp.csc_matrix(C + c_modal)
    b = Bi.toarray().T.astype(complex)
    for fq in f:
        iw = 2j * np.pi * fq
        s = iw + a
        u = spla.splu(sp.csc_matrix(K + s * C_full + s**2 * M, dtype=complex)).solve(b)
        expected = (Bo @ u)[:, 0] * (s / iw) ** 2
        i = np.argmin(np.abs(est.frequency_hz - fq))
        got = est.receptance_m_per_n[:, i]
        peak = np.abs(est.receptance_m_per_n).max(axis=1)
        assert np.all(np.abs(got - expected) / peak < 0.02)


def test_noise_lowers_coherence_but_h1_stays_unbiased_at_resonances():
    # Output noise is uncorrelated with the force, so H1 stays unbiased and the
    # coherence drops where the response is weak (Bendat & Piersol 9.2). With
    # 5 % noise on the response RMS only, at the five strongest accelerance
    # peaks (the measured quantity; receptance divides by w^2 and so magnifies
    # the noise at low frequency) the SNR is >> 1: the estimate stays within
    # 2 % there and the coherence above 0.99, while the coherence must fall
    # visibly (below 0.9) somewhere in the band.
    red, _ = reduced_chain()
    clean = simulate_impact(red, impact_count=5)
    noisy = simulate_impact(red, impact_count=5, noise_fraction=0.05, seed=3)
    # keep the force clean: noise on the response only for this check
    noisy.force_n[:] = clean.force_n
    e_clean = estimate_frf(clean.force_n, clean.acceleration_m_per_s2, clean.sample_rate_hz, fmax_hz=10000.0)
    e_noisy = estimate_frf(noisy.force_n, noisy.acceleration_m_per_s2, noisy.sample_rate_hz, fmax_hz=10000.0)
    drive = 2  # output 29 = driving point
    mag = np.abs(e_clean.accelerance[drive])
    top = np.argsort(mag)[-5:]
    rel = np.abs(e_noisy.accelerance[drive, top] - e_clean.accelerance[drive, top]) / mag[top]
    assert rel.max() < 0.02
    assert e_noisy.coherence[drive, top].min() > 0.99
    assert e_noisy.coherence[drive].min() < 0.9
    # seeded: the same seed gives the same records
    again = simulate_impact(red, impact_count=5, noise_fraction=0.05, seed=3)
    assert np.array_equal(again.acceleration_m_per_s2, noisy.acceleration_m_per_s2)


def test_hysteretic_reduction_is_refused_in_time_domain():
    red, _ = reduced_chain(loss_factor=0.02)
    with pytest.raises(ValueError, match="hysteretic"):
        simulate_impact(red)
