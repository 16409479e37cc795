"""1D meshing helpers for rails along x."""

from __future__ import annotations

import numpy as np


def graded_nodes(x_start_m: float, x_end_m: float, required_m, zones) -> np.ndarray:
    """Node x coordinates on [x_start, x_end] that contain every required point.

    ``zones`` is a list of ``(x0, x1, h)``: the largest element length h (m)
    on [x0, x1]; the last zone that covers a segment's midpoint wins, so list
    the coarse default first and the fine zones after it. Each interval
    between consecutive required points is split into equal elements no
    longer than its h (so required points are always nodes, and no element
    is longer than asked).
    """
    pts = np.unique(np.concatenate([[x_start_m, x_end_m], np.asarray(required_m, float)]))
    pts = pts[(pts >= x_start_m - 1e-12) & (pts <= x_end_m + 1e-12)]
    # Zone edges are breakpoints too, so an element never straddles a zone edge.
    edges = [z for (a, b, _) in zones for z in (a, b) if x_start_m < z < x_end_m]
    pts = np.unique(np.round(np.concatenate([pts, edges]), 10))
    out = [pts[0]]
    for a, b in zip(pts[:-1], pts[1:]):
        mid = 0.5 * (a + b)
        h = None
        for z0, z1, hz in zones:
            if z0 - 1e-12 <= mid <= z1 + 1e-12:
                h = hz
        if h is None:
            raise ValueError("zones must cover the whole rail")
        count = max(1, int(np.ceil((b - a) / h - 1e-9)))
        out.extend(a + (b - a) * np.arange(1, count + 1) / count)
    return np.asarray(out)
