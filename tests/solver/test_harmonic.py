"""Harmonic FRFs by modal superposition (railcorr.solvers.harmonic).

Reference systems are built here as plain matrices: a spring-mass chain
grounded at one end, with one discrete viscous damper (non-proportional
damping), so the checks do not depend on the FE models.
"""

from __future__ import annotations

import numpy as np
import pytest
import scipy.linalg as sla
import scipy.sparse as sp

from railcorr.solvers.harmonic import (
    accelerance,
    direct_receptance,
    mobility,
    modal_receptance,
    receptance,
    reduce_system,
)


def chain(n=30, mass_kg=0.5, k_n_per_m=2.0e7, ground_n_per_m=4.0e6, damper_at=3, damper_ns_per_m=60.0, grounded=True):
    """Spring-mass chain: K, M, C (sparse), natural frequencies (Hz), mass-normalised shapes."""
    K = np.zeros((n, n))
    for i in range(n - 1):
        K[i : i + 2, i : i + 2] += k_n_per_m * np.array([[1.0, -1.0], [-1.0, 1.0]])
    if grounded:
        K[0, 0] += ground_n_per_m
    M = mass_kg * np.eye(n)
    C = np.zeros((n, n))
    C[damper_at, damper_at] = damper_ns_per_m
    w2, phi = sla.eigh(K, M)
    w2 = np.clip(w2, 0.0, None)
    return sp.csr_matrix(K), sp.csr_matrix(M), sp.csr_matrix(C), np.sqrt(w2) / (2 * np.pi), phi


def operators(n, outputs, inputs):
    eye = sp.identity(n, format="csr")
    return eye[outputs], eye[inputs]


def test_all_modes_equal_direct_solve_with_nonproportional_damper():
    # With every mode kept the reduction is a change of basis, so the only
    # difference from (K + i w C - w^2 M) u = f is round-off: 1e-9 of the peak.
    K, M, C, fn, phi = chain()
    Bo, Bi = operators(30, [0, 5, 29], [29])
    f = np.linspace(5.0, 3000.0, 600)
    direct = direct_receptance(K, M, C, Bo, Bi, f)
    modal = modal_receptance(fn, phi, Bo, Bi, f, K=K, M=M, C=C)
    scale = np.abs(direct).max(axis=-1, keepdims=True)
    assert np.max(np.abs(modal - direct) / scale) < 1e-9
    # The same by per-frequency solution of the reduced system.
    modal_direct = modal_receptance(fn, phi, Bo, Bi, f, K=K, M=M, C=C, method="direct")
    assert np.max(np.abs(modal_direct - direct) / scale) < 1e-9


def test_diagonal_damping_approximation_is_not_what_we_do():
    # The discrete damper couples the modes; dropping the off-diagonal terms of
    # Phi^T C Phi changes the FRF by far more than round-off, which shows the
    # full matrix is really needed (and used) for non-proportional damping.
    K, M, C, fn, phi = chain(damper_ns_per_m=400.0)
    Bo, Bi = operators(30, [29], [29])
    f = np.linspace(5.0, 3000.0, 600)
    direct = direct_receptance(K, M, C, Bo, Bi, f)
    cm = phi.T @ (C @ phi)
    C_diag = sp.csr_matrix(M @ phi @ np.diag(np.diag(cm)) @ phi.T @ M)
    approx = direct_receptance(K, M, C_diag, Bo, Bi, f)
    assert np.max(np.abs(approx - direct)) / np.abs(direct).max() > 1e-3


def rms_relative_error(h, ref):
    """RMS over frequency of |h - ref| / |ref|: weighs anti-resonances, where
    truncation errors show, as much as resonances, where every method agrees."""
    return float(np.sqrt(np.mean(np.abs(h - ref) ** 2 / np.abs(ref) ** 2)))


def test_residual_term_improves_truncated_superposition():
    # Below the first truncated mode the truncated modes act as a static
    # flexibility (Ewins 2000, section 4.4). With it the error must fall well
    # below the plain truncation error (measured: 5-10 times here, so a factor
    # 4 is asked) and both must decrease as modes are added.
    K, M, C, fn, phi = chain()
    Bo, Bi = operators(30, [29, 20, 0], [29])
    errors = {}
    for m in (6, 10, 16):
        f = np.linspace(5.0, 0.5 * fn[m], 300)  # band below half the first dropped mode
        direct = direct_receptance(K, M, C, Bo, Bi, f)
        for res in (False, True):
            h = modal_receptance(fn[:m], phi[:, :m], Bo, Bi, f, K=K, M=M, C=C, residual=res)
            errors[m, res] = rms_relative_error(h, direct)
    for m in (6, 10, 16):
        assert errors[m, True] < 0.25 * errors[m, False]
    assert errors[16, True] < errors[10, True] < errors[6, True]
    assert errors[16, False] < errors[10, False] < errors[6, False]


def test_sdof_loss_factor_and_modal_damping_against_closed_form():
    # One mass on one spring: H = 1 / (k (1 + i eta) - w^2 m + i w (c + 2 zeta w_n m)).
    m_kg, k = 2.0, 8.0e6
    K = sp.csr_matrix([[k]])
    M = sp.csr_matrix([[m_kg]])
    C = sp.csr_matrix([[30.0]])
    wn = np.sqrt(k / m_kg)
    phi = np.array([[1.0 / np.sqrt(m_kg)]])
    B = sp.csr_matrix([[1.0]])
    f = np.linspace(10.0, 1500.0, 200)
    w = 2 * np.pi * f
    for eta, zeta in ((0.0, 0.0), (0.02, 0.0), (0.0, 0.01), (0.03, 0.01)):
        expected = 1.0 / (k * (1 + 1j * eta) - w**2 * m_kg + 1j * w * (30.0 + 2 * zeta * wn * m_kg))
        red = reduce_system([wn / (2 * np.pi)], phi, B, B, K=K, M=M, C=C, loss_factor=eta, modal_damping_ratio=zeta)
        h = receptance(red, f)[0, 0]
        assert np.allclose(h, expected, rtol=1e-10, atol=0.0)
        # mobility and accelerance by definition: i w H and -w^2 H
        assert np.allclose(mobility(red, f)[0, 0], 1j * w * expected, rtol=1e-10)
        assert np.allclose(accelerance(red, f)[0, 0], -(w**2) * expected, rtol=1e-10)
    # The loss-factor direct solve agrees as well.
    d = direct_receptance(K, M, C, B, B, f, loss_factor=0.02)[0, 0]
    assert np.allclose(d, 1.0 / (k * (1 + 0.02j) - w**2 * m_kg + 1j * w * 30.0), rtol=1e-10)


def test_free_free_chain_with_shifted_residual():
    # Free-free: K is singular, the rigid mode is kept (direct method) and the
    # residual uses K - sigma M. Below the first truncated mode the result must
    # match the direct solve far better than without the residual.
    K, M, C, fn, phi = chain(grounded=False)
    fn[0] = 0.0
    Bo, Bi = operators(30, [0, 29], [29])
    m = 10
    sigma = -(2 * np.pi * 20.0) ** 2
    f = np.linspace(30.0, 0.5 * fn[m], 200)
    direct = direct_receptance(K, M, C, Bo, Bi, f)
    kw = dict(K=K, M=M, C=C, method="direct", shift_rad2_per_s2=sigma)
    with_res = modal_receptance(fn[:m], phi[:, :m], Bo, Bi, f, residual=True, **kw)
    without = modal_receptance(fn[:m], phi[:, :m], Bo, Bi, f, residual=False, **kw)
    assert rms_relative_error(with_res, direct) < 0.25 * rms_relative_error(without, direct)
    with pytest.raises(ValueError):
        reduce_system(fn[:m], phi[:, :m], Bo, Bi, K=K, M=M)  # rigid mode refused by the state-space form


def test_mass_normalised_shapes_of_the_test_chain():
    # The reduction assumes Phi^T M Phi = I and Phi^T K Phi = W^2.
    K, M, C, fn, phi = chain()
    assert np.allclose(phi.T @ (M @ phi), np.eye(30), atol=1e-10)
    assert np.allclose(phi.T @ (K @ phi), np.diag((2 * np.pi * fn) ** 2), rtol=1e-8, atol=1e-3)
