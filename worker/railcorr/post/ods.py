"""Operating deflection shapes: paper Eq. 3.

At a frequency f the ODS is the vector of the imaginary parts of the
receptances (m/N) at the read-out positions for one excitation:

    ODS(f) = [Im H_1(f), Im H_2(f), ..., Im H_P(f)].

Near a lightly damped resonance the receptance is dominated by one mode and
is almost purely imaginary (``-i phi_o phi_i / (2 zeta w^2)``), so the ODS
approaches that mode's shape, scaled and with the sign of ``-phi_i`` (paper
section 2.2; Zhang et al., refs. [61, 62] of the paper). The receptance sign
must be the corrected one of :mod:`railcorr.post.frf`, or every ODS flips.
"""

from __future__ import annotations

import numpy as np

__all__ = ["ods_at", "ods_matrix"]


def ods_matrix(receptance_m_per_n: np.ndarray) -> np.ndarray:
    """ODS at every frequency: ``Im H`` transposed to (nf, positions), m/N.

    ``receptance_m_per_n`` is (positions, nf) for one direction and one excitation.
    """
    return np.imag(np.asarray(receptance_m_per_n)).T.copy()


def ods_at(frequency_hz: np.ndarray, receptance_m_per_n: np.ndarray, at_hz) -> tuple[np.ndarray, np.ndarray]:
    """ODS (len(at_hz), positions) in m/N at the requested frequencies.

    The imaginary part is interpolated linearly between
    the two nearest frequency lines, which keeps a peak picked between lines
    from being read off a neighbour. Returns (frequencies used in Hz, ODS).
    """
    f = np.asarray(frequency_hz, dtype=float)
    h = np.asarray(receptance_m_per_n)
    at = np.atleast_1d(np.asarray(at_hz, dtype=float))
    if np.any(at < f[0]) or np.any(at > f[-1]):
        raise ValueError(f"ods_at: frequencies must lie in [{f[0]:g}, {f[-1]:g}] Hz")
    values = np.empty((at.size, h.shape[0]))
    for i, fq in enumerate(at):
        values[i] = [np.interp(fq, f, row.imag) for row in h]
    return at, values
