"""The rail-seat model: point columns against a support distributed over the seat."""

import numpy as np
import pytest
from railcorr.models import build_model
from railcorr.post.receptance import sleeper_harmonics as harmonics_of
from railcorr.schema import TrackModel

SPANS = 4  # spans sampled, all in the 10 mm fine zone
ORDERS = np.arange(7, 18)  # sleeper-passing orders of the 20-80 mm band at 140 km/h (about 8-16)


def sleeper_harmonics(seat: str) -> tuple[np.ndarray, float]:
    """Amplitudes (m/N) of orders 7-17 of the static railhead receptance along the rail, and its mean.

    Over SPANS spans of the fine zone every 5 mm (railcorr.post.receptance).
    """
    h = harmonics_of(build_model(TrackModel(span_count=20, seat=seat, longitudinal="type-I")), spans=SPANS, orders=ORDERS)
    return h.amplitude_m_per_n, h.mean_m_per_n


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
