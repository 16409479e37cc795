"""The rail-seat model: point columns against a support distributed over the seat."""

import numpy as np
import pytest
import scipy.sparse as sp
from scipy.sparse.linalg import splu

from railcorr.models import build_model
from railcorr.schema import TrackModel

SPANS = 4  # spans sampled, all in the 10 mm fine zone
ORDERS = np.arange(7, 18)  # sleeper-passing orders of the 20-80 mm band at 140 km/h (about 8-16)


def sleeper_harmonics(seat: str) -> tuple[np.ndarray, float]:
    """Amplitudes (m/N) of orders 7-17 of the static railhead receptance along the rail, and its mean.

    The vertical deflection under a unit vertical load at the railhead, both
    at x, for x over SPANS spans of the fine zone every 5 mm; a Hann window
    over the whole record keeps the slow trend of the finite track out of the
    sleeper harmonics (bins SPANS * n).
    """
    m = build_model(TrackModel(span_count=20, seat=seat, longitudinal="type-I"))
    sleepers = np.array(m.info["sleepers_m"])
    first = sleepers[sleepers >= m.fine_zone_m[0] + 1e-9].min()
    n = SPANS * 120
    xs = first + 0.6 / 120 * np.arange(n)
    d = m.displacement_operator(xs, "z", "head_top")
    sol = splu(sp.csc_matrix(m.K)).solve(np.asarray(d.T.todense()))
    rec = np.einsum("ij,ji->i", np.asarray(d.todense()), sol)
    w = np.hanning(n)
    amp = 2 * np.abs(np.fft.rfft((rec - rec.mean()) * w)) / w.sum()
    return amp[SPANS * ORDERS], float(rec.mean())


@pytest.fixture(scope="module")
def harmonics():
    return {seat: sleeper_harmonics(seat) for seat in ("points", "distributed")}


def test_distributed_seat_removes_the_column_comb(harmonics):
    pts, mean_pts = harmonics["points"]
    dist, mean_dist = harmonics["distributed"]
    # The same pad stiffness in total: the mean static receptance barely
    # changes (0.5 %; measured 0.2 %, the support's lever within the seat).
    assert mean_dist == pytest.approx(mean_pts, rel=5e-3)
    # Expected from the support's own spatial spectrum: three points 70 mm
    # apart, |1 + 2 cos(2 pi n d / s)| / 3, against a uniform 140 mm seat,
    # |sinc(n L / s)|; summed over orders 7-17 their ratio is 0.14 (the
    # rail's bending filters both alike). Bound 0.3 for the sum; at orders
    # 8 and 9, next to the columns' own comb at s / d = 8.6, the support
    # spectra differ by 14-20 times: bound 0.2.
    assert dist.sum() < 0.3 * pts.sum()
    for order in (8, 9):
        k = order - ORDERS[0]
        assert dist[k] < 0.2 * pts[k]
