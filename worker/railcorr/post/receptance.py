"""Static railhead receptance along the rail and its sleeper-passing harmonics.

A wheel rolling over discrete supports feels the static vertical flexibility of the railhead
vary with its position in the span; the harmonics of that variation at the sleeper-passing
orders (span / wavelength) fall into the 20-80 mm band at 140 km/h (orders about 8-16) and put
a comb into the contact force. Used to compare the seat models (points against distributed)
and the fidelities (beam against solid): docs/vehicle-track.md, docs/solid.md.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.sparse as sp
from scipy.sparse.linalg import splu


@dataclass
class SleeperHarmonics:
    """``x_m``: positions from the first sampled sleeper (m); ``receptance_m_per_n``: static vertical
    railhead deflection under a unit vertical railhead load, both at x (m/N); ``amplitude_m_per_n``:
    single-sided amplitudes at ``orders`` (m/N); ``mean_m_per_n``: mean receptance (m/N)."""

    x_m: np.ndarray
    receptance_m_per_n: np.ndarray
    orders: np.ndarray
    amplitude_m_per_n: np.ndarray
    mean_m_per_n: float


def sleeper_harmonics(model, spans: int = 4, orders=np.arange(7, 18), points_per_span: int = 120,
                      span_m: float = 0.6) -> SleeperHarmonics:
    """Harmonics of the static head receptance over ``spans`` spans of a beam track's fine zone.

    ``model`` is a beam-fidelity track (:func:`railcorr.models.build_model`); the record starts at
    the first sleeper inside the fine zone and holds ``spans * points_per_span`` points. A Hann
    window over the whole record keeps the slow trend of the finite track out of the harmonics,
    which sit at FFT bins ``spans * order``.
    """
    orders = np.asarray(orders, dtype=int)
    sleepers = np.array(model.info["sleepers_m"])
    first = sleepers[sleepers >= model.fine_zone_m[0] + 1e-9].min()
    n = spans * points_per_span
    xs = first + span_m / points_per_span * np.arange(n)
    d = model.displacement_operator(xs, "z", "head_top")
    sol = splu(sp.csc_matrix(model.K)).solve(np.asarray(d.T.todense()))
    rec = np.einsum("ij,ji->i", np.asarray(d.todense()), sol)
    w = np.hanning(n)
    amp = 2 * np.abs(np.fft.rfft((rec - rec.mean()) * w)) / w.sum()
    return SleeperHarmonics(xs - first, rec, orders, amp[spans * orders], float(rec.mean()))
