"""Harmonic frequency response functions by modal superposition.

The structure is ``M u'' + C u' + K (1 + i eta) u = f`` on its free degrees of
freedom (SI units: u in m, f in N, K in N/m, M in kg, C in N s/m). ``C`` holds
the discrete viscous dampers of the model (pads, ballast): it is *not*
proportional, so the undamped modes do not decouple it. The loss factor
``eta`` is structural (hysteretic) damping on the whole stiffness.

Method (see ``docs/validation-frf.md``):

1. The ``m`` kept undamped modes ``Phi`` (mass-normalised, ``Phi^T M Phi = I``,
   circular frequencies ``w_j``) reduce the system to
   ``q'' + (Phi^T C Phi + 2 zeta W) q' + W^2 (1 + i eta) q = Phi^T f``. The full
   (non-diagonal) modal damping matrix ``Phi^T C Phi`` is kept, so the
   coupling of modes by discrete dampers is exact within the kept basis.
   ``zeta`` is an optional modal damping ratio added to every mode (material
   damping of the rail).
2. That reduced system is written in first-order form with the scaled state
   ``z = [W q, q']`` and diagonalised once (complex modes, ``numpy.linalg.eig``
   on a ``2m x 2m`` matrix). The receptance is then a sum of first-order
   poles, ``H(s) = sum_k L_k R_k / (s - lambda_k)``, cheap at any number of
   frequencies, and the same poles give an exact time integration
   (:mod:`railcorr.solvers.impact`). A constant complex stiffness is just a
   complex matrix in this form, so hysteretic damping is exact in the
   frequency domain too.
3. Residual (static) compensation: the modes above the kept ones respond
   quasi-statically below their frequencies, so their contribution is
   ``R = B_o K^-1 B_i^T - Phi_o W^-2 Phi_i^T`` (one sparse LU of K, solved for
   the few input columns). With loss factor, ``R / (1 + i eta)``. For a
   structure with a singular K (free-free) pass ``shift_rad2_per_s2 = sigma < 0``:
   K - sigma M is factorised instead and the kept terms use ``w_j^2 - sigma``;
   the rigid-body modes must then be among the kept modes, and the residual
   is exact at ``w^2 = sigma`` and a good approximation below the first
   truncated mode (the classic "shifted" residual flexibility).

Sign conventions: ``e^{i w t}`` time dependence, so a mass-like response is
``-1 / (w^2 m)``; receptance ``H = u / f`` (m/N), mobility ``i w H`` (m/(N s)),
accelerance ``-w^2 H`` (m/(N s^2)).

References: Ewins, *Modal Testing*, 2nd ed. (2000), sections 2.3 (FRF forms)
and 4.4 (residual terms); Craig & Kurdila, *Fundamentals of Structural
Dynamics* (2006), chapter 14 (mode-acceleration / residual flexibility).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.sparse as sp
import scipy.sparse.linalg as spla

__all__ = [
    "ReducedSystem",
    "reduce_system",
    "receptance",
    "mobility",
    "accelerance",
    "direct_receptance",
    "modal_receptance",
]


@dataclass
class ReducedSystem:
    """A modal reduction between chosen inputs and outputs, in complex-mode form.

    Attributes (SI units):
        natural_frequency_hz: (m,) undamped natural frequencies of the kept modes, Hz.
        poles_1_per_s: (2m,) complex poles ``lambda_k`` of the reduced first-order
            system, 1/s (negative real part = decay rate).
        left_m: (r, 2m) displacement output factors (m per unit modal state).
        right_n: (2m, q) input factors (per N), so ``H(s) = left @ diag(1/(s-lambda)) @ right``.
        accel_left: (r, 2m) acceleration output factors (``phi_o V2 diag(lambda)``).
        feedthrough_1_per_kg: (r, q) direct term of the acceleration,
            ``Phi_o Phi_i^T`` (1/kg): acceleration = accel_left @ p + feedthrough @ f.
        residual_m_per_n: (r, q) static residual flexibility of the truncated modes, m/N
            (zeros when not computed).
        loss_factor: structural loss factor used, -.
        shift_rad2_per_s2: the shift sigma used for the residual (0 for a fixed structure).
        phi_out, phi_in: (r, m) and (q, m) mode shapes at outputs and inputs (m / sqrt(kg)).
        modal_damping: (m, m) reduced viscous damping ``Phi^T C Phi + 2 zeta W`` (1/s).
    """

    natural_frequency_hz: np.ndarray
    poles_1_per_s: np.ndarray
    left_m: np.ndarray
    right_n: np.ndarray
    accel_left: np.ndarray
    feedthrough_1_per_kg: np.ndarray
    residual_m_per_n: np.ndarray
    loss_factor: float
    shift_rad2_per_s2: float
    phi_out: np.ndarray
    phi_in: np.ndarray
    modal_damping: np.ndarray

    @property
    def output_count(self) -> int:
        return self.left_m.shape[0]

    @property
    def input_count(self) -> int:
        return self.right_n.shape[1]

    def receptance_at(self, s_1_per_s: np.ndarray, residual: bool = True) -> np.ndarray:
        """Receptance ``H(s)`` (r, q, ns) at complex Laplace variables ``s`` (1/s).

        ``s = i w`` gives the ordinary FRF; ``s = i w + a`` gives the FRF of the
        same system seen through an exponential window ``e^{-a t}`` (used to
        compare with windowed impact estimates).
        """
        s = np.atleast_1d(np.asarray(s_1_per_s, dtype=complex))
        inv = 1.0 / (s[None, :] - self.poles_1_per_s[:, None])  # (2m, ns)
        # H[o, i, f] = sum_k L[o,k] R[k,i] inv[k,f]
        h = np.einsum("ok,ki,kf->oif", self.left_m, self.right_n, inv, optimize=True)
        if residual:
            h = h + (self.residual_m_per_n / (1.0 + 1j * self.loss_factor))[:, :, None]
        return h

    def windowed_receptance(self, frequency_hz: np.ndarray, decay_rate_1_per_s: float, residual: bool = True) -> np.ndarray:
        """What an H1 estimate through an exponential window ``e^{-a t}`` should give, m/N, (r, q, nf).

        The windowed accelerance is the system's at ``s = i w + a``; the
        estimate turns it into receptance with the real ``(i w)^2``, so the
        expected value is ``H(s) s^2 / (i w)^2`` (not ``H(s)``: the two differ
        where ``w`` is comparable to ``a``).
        """
        iw = 2j * np.pi * np.asarray(frequency_hz, dtype=float)
        s = iw + decay_rate_1_per_s
        return self.receptance_at(s, residual=residual) * ((s / iw) ** 2)[None, None, :]


def _as_dense_rows(op) -> np.ndarray:
    if sp.issparse(op):
        return op.toarray()
    return np.atleast_2d(np.asarray(op, dtype=float))


def reduce_system(
    frequency_hz: np.ndarray,
    shapes: np.ndarray,
    out_operator,
    in_operator,
    *,
    K=None,
    M=None,
    C=None,
    loss_factor: float = 0.0,
    modal_damping_ratio: float = 0.0,
    residual: bool = True,
    shift_rad2_per_s2: float = 0.0,
) -> ReducedSystem:
    """Build the complex-mode reduced system between inputs and outputs.

    Args:
        frequency_hz: (m,) undamped natural frequencies of the kept modes, Hz (> 0).
        shapes: (n, m) mass-normalised mode shapes on the free dofs.
        out_operator: (r, n) sparse or dense operator giving output displacements (m)
            from dof displacements (e.g. ``FEModel.readout_operator``).
        in_operator: (q, n) operator of the inputs: force ``f`` (N) at input ``i``
            acts on the dofs as ``in_operator[i].T * f`` (the transpose of the
            displacement operator at the point, by reciprocity).
        K, M: sparse stiffness (N/m) and mass (kg) matrices; K (or K - sigma M) is
            factorised for the residual term. Required when ``residual``.
        C: sparse viscous damping matrix (N s/m) of the discrete dampers, or None.
        loss_factor: structural loss factor eta (complex stiffness K (1 + i eta)), -.
        modal_damping_ratio: viscous damping ratio zeta added to every kept mode, -.
        residual: add the static residual flexibility of the truncated modes.
        shift_rad2_per_s2: sigma (rad^2/s^2, <= 0) for structures with a singular K.

    Rigid-body modes (frequency 0) cannot be scaled in the first-order form
    used here; give such a structure a very soft support, or use
    :func:`modal_receptance` with ``method="direct"``.
    """
    f_hz = np.asarray(frequency_hz, dtype=float)
    if np.any(f_hz <= 0.0):
        raise ValueError("reduce_system: every kept mode needs a positive frequency (rigid-body modes: see docstring)")
    phi = np.asarray(shapes, dtype=float)
    w = 2.0 * np.pi * f_hz
    m = w.size
    Bo = out_operator
    Bi = in_operator
    phi_o = np.atleast_2d(np.asarray(Bo @ phi))  # (r, m) shapes at the outputs
    phi_i = np.atleast_2d(np.asarray(Bi @ phi))  # (q, m) shapes at the inputs

    cm = np.zeros((m, m))
    if C is not None and (not sp.issparse(C) or C.nnz > 0):
        cm = phi.T @ np.asarray(C @ phi)
        cm = 0.5 * (cm + cm.T)
    cm = cm + np.diag(2.0 * modal_damping_ratio * w)

    # First-order form with z = [W q, q']: z' = A z + [0; Phi_i^T] f. Scaling
    # the first block by W keeps both blocks of A of the order of w, which
    # keeps the eigen-decomposition well conditioned (the unscaled companion
    # form mixes 1 with w^2 ~ 1e10).
    A = np.zeros((2 * m, 2 * m), dtype=complex)
    A[:m, m:] = np.diag(w)
    A[m:, :m] = -np.diag(w * (1.0 + 1j * loss_factor))
    A[m:, m:] = -cm
    lam, V = np.linalg.eig(A)
    Vinv = np.linalg.solve(V, np.eye(2 * m))
    right = Vinv[:, m:] @ phi_i.T  # (2m, q)
    left = (phi_o / w[None, :]) @ V[:m, :]  # u = Phi_o q = Phi_o W^-1 z1
    accel_left = (phi_o @ V[m:, :]) * lam[None, :]
    feedthrough = phi_o @ phi_i.T

    res = np.zeros((phi_o.shape[0], phi_i.shape[0]))
    if residual:
        if K is None:
            raise ValueError("reduce_system: the residual term needs K (and M when shifted)")
        Kf = sp.csc_matrix(K, dtype=float)
        if shift_rad2_per_s2 != 0.0:
            if M is None:
                raise ValueError("reduce_system: a shifted residual needs M")
            Kf = sp.csc_matrix(Kf - shift_rad2_per_s2 * sp.csc_matrix(M))
        lu = spla.splu(Kf)
        rhs = _as_dense_rows(Bi).T  # (n, q)
        static = lu.solve(rhs)
        full = np.asarray(Bo @ static)
        kept = (phi_o / (w**2 - shift_rad2_per_s2)[None, :]) @ phi_i.T
        res = full - kept
    return ReducedSystem(
        natural_frequency_hz=f_hz,
        poles_1_per_s=lam,
        left_m=left,
        right_n=right,
        accel_left=accel_left,
        feedthrough_1_per_kg=feedthrough,
        residual_m_per_n=res,
        loss_factor=float(loss_factor),
        shift_rad2_per_s2=float(shift_rad2_per_s2),
        phi_out=phi_o,
        phi_in=phi_i,
        modal_damping=cm,
    )


def receptance(reduced: ReducedSystem, frequency_hz: np.ndarray, residual: bool = True) -> np.ndarray:
    """Receptance H (r, q, nf) in m/N at real frequencies (Hz)."""
    s = 2j * np.pi * np.asarray(frequency_hz, dtype=float)
    return reduced.receptance_at(s, residual=residual)


def mobility(reduced: ReducedSystem, frequency_hz: np.ndarray, residual: bool = True) -> np.ndarray:
    """Mobility ``i w H`` (r, q, nf) in m/(N s)."""
    f = np.asarray(frequency_hz, dtype=float)
    return (2j * np.pi * f) * receptance(reduced, f, residual)


def accelerance(reduced: ReducedSystem, frequency_hz: np.ndarray, residual: bool = True) -> np.ndarray:
    """Accelerance ``-w^2 H`` (r, q, nf) in m/(N s^2)."""
    f = np.asarray(frequency_hz, dtype=float)
    return -((2.0 * np.pi * f) ** 2) * receptance(reduced, f, residual)


def modal_receptance(
    frequency_hz_modes: np.ndarray,
    shapes: np.ndarray,
    out_operator,
    in_operator,
    frequency_hz: np.ndarray,
    *,
    K=None,
    M=None,
    C=None,
    loss_factor: float = 0.0,
    modal_damping_ratio: float = 0.0,
    residual: bool = True,
    shift_rad2_per_s2: float = 0.0,
    method: str = "complex_modes",
) -> np.ndarray:
    """Receptance (r, q, nf) in m/N by modal superposition, in one call.

    ``method="complex_modes"`` uses :func:`reduce_system`; ``method="direct"``
    solves the reduced ``m x m`` system at every frequency (slower, but it
    accepts rigid-body modes at 0 Hz). Both keep the full ``Phi^T C Phi``.
    """
    if method == "complex_modes":
        red = reduce_system(
            frequency_hz_modes, shapes, out_operator, in_operator, K=K, M=M, C=C,
            loss_factor=loss_factor, modal_damping_ratio=modal_damping_ratio,
            residual=residual, shift_rad2_per_s2=shift_rad2_per_s2,
        )
        return receptance(red, frequency_hz, residual=residual)
    if method != "direct":
        raise ValueError(f"method must be 'complex_modes' or 'direct', got {method!r}")
    phi = np.asarray(shapes, dtype=float)
    w = 2.0 * np.pi * np.asarray(frequency_hz_modes, dtype=float)
    phi_o = np.atleast_2d(np.asarray(out_operator @ phi))
    phi_i = np.atleast_2d(np.asarray(in_operator @ phi))
    cm = np.zeros((w.size, w.size))
    if C is not None:
        cm = phi.T @ np.asarray(C @ phi)
    cm = cm + np.diag(2.0 * modal_damping_ratio * w)
    kc = np.diag(w**2 * (1.0 + 1j * loss_factor))
    out = np.empty((phi_o.shape[0], phi_i.shape[0], np.size(frequency_hz)), dtype=complex)
    res = 0.0
    if residual:
        Kf = sp.csc_matrix(K, dtype=float)
        if shift_rad2_per_s2 != 0.0:
            Kf = sp.csc_matrix(Kf - shift_rad2_per_s2 * sp.csc_matrix(M))
        static = spla.splu(Kf).solve(_as_dense_rows(in_operator).T)
        res = np.asarray(out_operator @ static) - (phi_o / (w**2 - shift_rad2_per_s2)) @ phi_i.T
        res = res / (1.0 + 1j * loss_factor)
    for j, f in enumerate(np.asarray(frequency_hz, dtype=float)):
        om = 2.0 * np.pi * f
        dyn = kc + 1j * om * cm - om**2 * np.eye(w.size)
        out[:, :, j] = phi_o @ np.linalg.solve(dyn, phi_i.T) + res
    return out


def direct_receptance(K, M, C, out_operator, in_operator, frequency_hz: np.ndarray, loss_factor: float = 0.0) -> np.ndarray:
    """Reference receptance (r, q, nf) in m/N from ``(K(1+i eta) + i w C - w^2 M) u = B_i^T f``.

    One sparse LU per frequency: exact for the FE model, meant for checks on
    small models and a few frequencies.
    """
    K = sp.csc_matrix(K, dtype=complex)
    M = sp.csc_matrix(M, dtype=complex)
    Cm = sp.csc_matrix(C, dtype=complex) if C is not None else sp.csc_matrix(K.shape, dtype=complex)
    rhs = _as_dense_rows(in_operator).T.astype(complex)
    Bo = out_operator
    f = np.atleast_1d(np.asarray(frequency_hz, dtype=float))
    out = np.empty((Bo.shape[0], rhs.shape[1], f.size), dtype=complex)
    for j, fj in enumerate(f):
        om = 2.0 * np.pi * fj
        dyn = sp.csc_matrix(K * (1.0 + 1j * loss_factor) + 1j * om * Cm - om**2 * M)
        u = spla.splu(dyn).solve(rhs)
        out[:, :, j] = np.asarray(Bo @ u)
    return out
