"""Kalker's linear creep coefficients C11, C22, C23.

Values of J. J. Kalker, *Three-dimensional elastic bodies in rolling
contact*, Kluwer 1990, Appendix E, Table E3 (also reproduced in Iwnicki
(ed.), *Handbook of Railway Vehicle Dynamics*, CRC 2006, ch. 4), typed in
here for Poisson's ratio 0, 0.25 and 0.5 on the semi-axis-ratio grid
``a/b = 0.1 ... 1`` and ``b/a = 0.9 ... 0.1`` (a along the rolling direction x,
b lateral). The linear theory gives, for creepages xi (longitudinal), eta
(lateral) and spin phi (1/m), the tangential forces **on the wheel**::

    Fx = -G a b C11 xi
    Fy = -G a b (C22 eta + sqrt(a b) C23 phi)

Between tabulated nodes we interpolate linearly in the ratio and
quadratically through the three Poisson nodes (exact at the nodes). Outside
the grid the end values are held, which is safe for wheel-rail patches
(a/b between about 0.3 and 3).
"""

from __future__ import annotations

import numpy as np

#: Semi-axis ratio a/b of the table columns (the b/a half written as 1/(b/a)).
_RATIO_A_OVER_B = np.array(
    [0.1, 0.2, 0.3, 0.4, 0.5, 0.6, 0.7, 0.8, 0.9, 1.0]
    + [1.0 / g for g in (0.9, 0.8, 0.7, 0.6, 0.5, 0.4, 0.3, 0.2, 0.1)]
)
_POISSON_NODES = np.array([0.0, 0.25, 0.5])

# Rows: nu = 0, 0.25, 0.5. Columns: _RATIO_A_OVER_B. Kalker (1990), Table E3.
_C11 = np.array(
    [
        [2.51, 2.59, 2.68, 2.78, 2.88, 2.98, 3.09, 3.19, 3.29, 3.40, 3.51, 3.65, 3.82, 4.06, 4.37, 4.84, 5.57, 6.96, 10.7],
        [3.31, 3.37, 3.44, 3.53, 3.62, 3.72, 3.81, 3.91, 4.01, 4.12, 4.22, 4.36, 4.54, 4.78, 5.10, 5.57, 6.34, 7.78, 11.7],
        [4.85, 4.81, 4.80, 4.82, 4.83, 4.91, 4.97, 5.05, 5.12, 5.20, 5.30, 5.42, 5.58, 5.80, 6.11, 6.57, 7.34, 8.82, 12.9],
    ]
)
_C22 = np.array(
    [
        [2.51, 2.59, 2.68, 2.78, 2.88, 2.98, 3.09, 3.19, 3.29, 3.40, 3.51, 3.65, 3.82, 4.06, 4.37, 4.84, 5.57, 6.96, 10.7],
        [2.52, 2.63, 2.75, 2.88, 3.01, 3.14, 3.28, 3.41, 3.54, 3.67, 3.81, 3.99, 4.21, 4.50, 4.90, 5.48, 6.40, 8.14, 12.8],
        [2.53, 2.66, 2.81, 2.98, 3.14, 3.31, 3.48, 3.65, 3.82, 3.98, 4.16, 4.39, 4.67, 5.04, 5.56, 6.31, 7.51, 9.79, 16.0],
    ]
)
_C23 = np.array(
    [
        [0.334, 0.483, 0.607, 0.720, 0.827, 0.930, 1.03, 1.13, 1.23, 1.33, 1.44, 1.58, 1.76, 2.01, 2.35, 2.88, 3.79, 5.72, 12.2],
        [0.473, 0.603, 0.715, 0.823, 0.929, 1.03, 1.14, 1.25, 1.36, 1.47, 1.59, 1.75, 1.95, 2.23, 2.62, 3.24, 4.32, 6.63, 14.6],
        [0.731, 0.809, 0.889, 0.977, 1.07, 1.18, 1.29, 1.40, 1.51, 1.63, 1.77, 1.94, 2.18, 2.50, 2.96, 3.70, 5.01, 7.89, 18.0],
    ]
)


def _poisson_weights(nu: float) -> np.ndarray:
    """Lagrange weights of the quadratic through the three Poisson nodes."""
    w = np.ones(3)
    for i in range(3):
        for j in range(3):
            if i != j:
                w[i] *= (nu - _POISSON_NODES[j]) / (_POISSON_NODES[i] - _POISSON_NODES[j])
    return w


def kalker_coefficients(a_over_b: float, poisson_ratio: float) -> tuple[float, float, float]:
    """Kalker's ``(C11, C22, C23)`` (dimensionless) for a patch ratio a/b and Poisson's ratio.

    ``a`` is the semi-axis along the rolling direction, ``b`` the lateral one.
    """
    if not 0.0 <= poisson_ratio <= 0.5:
        raise ValueError("poisson_ratio must be within [0, 0.5] (the range of Kalker's table)")
    if not a_over_b > 0.0:
        raise ValueError("a_over_b must be positive")
    w = _poisson_weights(poisson_ratio)
    ratio = float(np.clip(a_over_b, _RATIO_A_OVER_B[0], _RATIO_A_OVER_B[-1]))
    out = []
    for table in (_C11, _C22, _C23):
        row = w @ table
        out.append(float(np.interp(ratio, _RATIO_A_OVER_B, row)))
    return out[0], out[1], out[2]
