"""FRF estimation (paper Eq. 2), ODS (Eq. 3), peak picking and dispersion points."""

from __future__ import annotations

import numpy as np
import pyFRF
import pytest
import scipy.linalg as sla
import scipy.sparse as sp

from railcorr.post.dispersion import dispersion_by_family, dispersion_points
from railcorr.post.frf import accelerance_to_receptance, estimate_frf, exponential_window, force_window
from railcorr.post.ods import ods_at, ods_matrix
from railcorr.post.peaks import find_frf_peaks
from railcorr.solvers.harmonic import receptance, reduce_system
from railcorr.solvers.impact import simulate_impact
from test_harmonic import chain, operators
from test_impact import reduced_chain


def test_h1_and_coherence_equal_pyfrf_on_the_same_signals():
    # pyFRF (H1 = S_fx / S_ff averaged over measurements, receptance from
    # acceleration by (-i/w)^2) is the known-good reference: on identical
    # signals without windows both must agree to round-off (measured 7e-13).
    red, _ = reduced_chain()
    rec = simulate_impact(red, impact_count=5, noise_fraction=0.05, seed=1)
    est = estimate_frf(rec.force_n, rec.acceleration_m_per_s2, rec.sample_rate_hz, exp_end_fraction=None)
    ref = pyFRF.FRF(
        int(rec.sample_rate_hz), exc=rec.force_n[:, None, :], resp=rec.acceleration_m_per_s2,
        exc_type="f", resp_type="a", window="none",
    )
    h_ref = ref.get_FRF(frf_estimator="H1", frf_form="receptance")[:, 0, 1:]
    coh_ref = ref.get_coherence()[:, 1:]
    assert np.allclose(ref.get_f_axis()[1:], est.frequency_hz)
    assert np.max(np.abs(h_ref - est.receptance_m_per_n) / np.abs(est.receptance_m_per_n)) < 1e-9
    assert np.max(np.abs(coh_ref - est.coherence)) < 1e-9
    assert est.coherence.min() < 0.99  # the noise is seen


def test_receptance_sign_is_corrected():
    # Below its resonance a spring-mass is stiffness-controlled: receptance ~ +1/k
    # (in phase with the force) while the acceleration is in anti-phase. The
    # printed paper Eq. 2 (divide by +(2 pi f)^2) would give -1/k.
    k, m_kg = 1.0e6, 1.0
    f = np.array([1.0, 5.0, 10.0])
    w = 2 * np.pi * f
    acc = -(w**2) / (k - w**2 * m_kg)  # accelerance of the spring-mass
    h = accelerance_to_receptance(acc, f)
    assert np.allclose(h, 1.0 / (k - w**2 * m_kg), rtol=1e-12)
    assert np.all(h > 0)


def test_windows():
    w, a = exponential_window(1000, 1000.0, 0.01)
    assert w[0] == 1.0 and np.exp(-a * 1.0) == pytest.approx(0.01)
    fw = force_window(1000, 1000.0, 0.1, 0.05)
    t = np.arange(1000) / 1000.0
    assert np.all(fw[t <= 0.1] == 1.0) and np.all(fw[t >= 0.15] == 0.0)
    assert fw[125] == pytest.approx(0.5, abs=0.02)  # half-way down the cosine taper


def test_force_window_removes_force_noise_away_from_the_pulse():
    # With noise on the force channel, H1 is biased low (noise adds to S_ff).
    # The force window keeps the pulse and zeroes the noise elsewhere, so the
    # estimate at the strongest accelerance peaks moves back to the clean value.
    red, _ = reduced_chain()
    clean = simulate_impact(red, impact_count=5)
    noisy = simulate_impact(red, impact_count=5, noise_fraction=0.3, seed=7)
    noisy.acceleration_m_per_s2[:] = clean.acceleration_m_per_s2  # noise on the force only
    args = (noisy.sample_rate_hz,)
    e0 = estimate_frf(clean.force_n, clean.acceleration_m_per_s2, *args, fmax_hz=10000.0)
    e1 = estimate_frf(noisy.force_n, noisy.acceleration_m_per_s2, *args, fmax_hz=10000.0)
    e2 = estimate_frf(noisy.force_n, noisy.acceleration_m_per_s2, *args, fmax_hz=10000.0,
                      force_window_s=noisy.pulse_start_s + 3 * noisy.pulse_duration_s)
    drive = 2
    top = np.argsort(np.abs(e0.accelerance[drive]))[-20:]
    err1 = np.abs(e1.accelerance[drive, top] / e0.accelerance[drive, top] - 1).mean()
    err2 = np.abs(e2.accelerance[drive, top] / e0.accelerance[drive, top] - 1).mean()
    assert err2 < 0.2 * err1


def test_ods_approaches_mode_shape_at_resonance():
    # Near a lightly damped resonance the receptance column is ~ -i phi phi_i /
    # (2 zeta w^2): Im H along the chain is proportional to the mode shape
    # (paper section 2.2). MAC > 0.999 is asked for the first three modes
    # (well-separated, zeta = 0.5 %: the neighbours contribute ~ zeta).
    K, M, C, fn, phi = chain(damper_ns_per_m=0.0)
    n = 30
    Bo, Bi = operators(n, list(range(n)), [n - 1])
    red = reduce_system(fn, phi, Bo, Bi, K=K, M=M, C=C, modal_damping_ratio=0.005)
    f = np.linspace(10.0, 400.0, 4000)
    h = receptance(red, f)[:, 0, :]
    assert ods_matrix(h).shape == (f.size, n)
    used, values = ods_at(f, h, fn[:3])
    for j in range(3):
        v, s = values[j], phi[:, j]
        mac = (v @ s) ** 2 / ((v @ v) * (s @ s))
        assert mac > 0.999
        # sign: Im H ~ -phi phi_i, so the ODS has the sign of -phi_i * phi
        assert np.sign(v @ s) == -np.sign(phi[n - 1, j])
    with pytest.raises(ValueError):
        ods_at(f, h, [5000.0])


def free_rod(length_m=1.6, elements=160, e_pa=210e9, rho=7850.0, area_m2=1e-3):
    """Free-free rod of linear elements, consistent mass; a 1 N/m spring at one
    end removes the rigid-body mode (it moves to ~0.1 Hz)."""
    n = elements + 1
    h = length_m / elements
    ke = e_pa * area_m2 / h * np.array([[1.0, -1.0], [-1.0, 1.0]])
    me = rho * area_m2 * h / 6.0 * np.array([[2.0, 1.0], [1.0, 2.0]])
    K = np.zeros((n, n))
    M = np.zeros((n, n))
    for i in range(elements):
        K[i : i + 2, i : i + 2] += ke
        M[i : i + 2, i : i + 2] += me
    K[0, 0] += 1.0
    w2, phi = sla.eigh(K, M)
    return sp.csr_matrix(K), sp.csr_matrix(M), np.sqrt(w2) / (2 * np.pi), phi


def test_free_rod_peaks_and_dispersion_points():
    # Free-free rod: f_N = N c / (2 L), c = sqrt(E / rho) = 5172 m/s, so the
    # points k = N pi / L lie on f = c k / (2 pi) (paper section 4.1.1).
    # Error budget: consistent-mass linear elements over-estimate f_N by
    # (k h)^2 / 24 (0.06 % at N = 6 with h = 10 mm); peak interpolation on a
    # 1 Hz grid is far below that. 0.3 % is asked.
    L, E, rho = 1.6, 210e9, 7850.0
    c = np.sqrt(E / rho)
    K, M, fn, phi = free_rod(L, e_pa=E, rho=rho)
    n = K.shape[0]
    Bo, Bi = operators(n, [n - 1], [n - 1])
    keep = fn < 20000.0
    # No residual: the 1 N/m support makes K ill-conditioned (1e11 spread), and
    # peak frequencies do not need it (modes to twice the band are kept).
    red = reduce_system(fn[keep], phi[:, keep], Bo, Bi, modal_damping_ratio=0.002, residual=False)
    f = np.arange(100.0, 10000.0, 1.0)
    h = receptance(red, f)[0, 0]
    peaks = find_frf_peaks(f, h, prominence_db=10.0, mode_frequency_hz=fn, families=["longitudinal"] * fn.size)
    assert len(peaks) == 6  # 1617 Hz x N for N = 1..6 below 10 kHz
    for p in peaks:
        assert p.family == "longitudinal"
        assert abs(p.frequency_hz - p.mode_frequency_hz) < 1.0  # within one line
    number, k, freq = dispersion_points([p.frequency_hz for p in peaks], L)
    assert list(number) == [1, 2, 3, 4, 5, 6]
    assert np.allclose(freq, c * k / (2 * np.pi), rtol=3e-3)
    grouped = dispersion_by_family([p.as_dict() for p in peaks], L)
    assert grouped[0]["family"] == "longitudinal"
    assert np.allclose(grouped[0]["wavenumber_rad_per_m"], k)


def test_peak_prominence_threshold():
    # Two resonances with a shallow ripple between them: a 6 dB prominence
    # keeps the two resonances and ignores the ripple.
    f = np.linspace(1.0, 1000.0, 5000)
    h = 1.0 / (300.0**2 - f**2 + 2j * 0.01 * 300.0 * f) + 1.0 / (700.0**2 - f**2 + 2j * 0.01 * 700.0 * f)
    h = h * (1.0 + 0.01 * np.sin(f / 3.0))  # a 0.1 dB ripple
    peaks = find_frf_peaks(f, h, prominence_db=6.0)
    assert [round(p.frequency_hz) for p in peaks] == [300, 700]
