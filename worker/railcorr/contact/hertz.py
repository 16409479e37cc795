"""Hertz normal contact of two non-conforming bodies (elliptical patch).

Theory: K. L. Johnson, *Contact Mechanics*, Cambridge 1985, section 4.2
(general profiles) with the elliptic-integral relations of section 3.6.
For principal relative curvatures ``A = 1/(2 Rx)`` (rolling direction x) and
``B = 1/(2 Ry)`` (lateral y), a normal load P gives an elliptical patch of
semi-axes ``a`` (along x) and ``b`` (along y) and a peak pressure
``p0 = 3 P / (2 pi a b)``. With ``a_maj >= b_min`` and eccentricity
``e^2 = 1 - (b_min / a_maj)^2`` Johnson's relations read::

    A_maj = p0 b_min / (E* a_maj^2 e^2) * (K(e) - E(e))
    A_min = p0 b_min / (E* a_maj^2 e^2) * ((a_maj/b_min)^2 E(e) - K(e))
    delta = p0 b_min K(e) / E*

where ``A_maj`` is the smaller curvature sum (the major axis lies along its
direction), K and E the complete elliptic integrals of the first and second
kind, and ``1/E* = (1 - nu1^2)/E1 + (1 - nu2^2)/E2``. Dividing the first two
gives an equation for e alone, solved here with ``scipy.special.ellipk`` /
``ellipe`` (parameter m = e^2) and Brent's method; no table look-up.

Since ``delta`` scales with ``P^(2/3)``, the force-approach law is
``P = C_H delta^1.5`` with one constant ``C_H`` per geometry.

Sign convention: ``delta`` > 0 is the approach (interpenetration of the
undeformed profiles); ``delta <= 0`` means the bodies are apart and the force
is zero (loss of contact).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy.optimize import brentq
from scipy.special import ellipe, ellipk

#: 54E1 railhead crown (running-surface) radius, m: the profile of
#: EN 13674-1 has a 300 mm central arc, then 80 mm and 13 mm arcs towards the
#: gauge corner. A wheel on a tangent track runs on the central arc.
RAIL_54E1_CROWN_RADIUS_M = 0.300


@dataclass(frozen=True)
class HertzContact:
    """Hertz constants of one contact geometry.

    Attributes
    ----------
    c_hertz_n_per_m15:
        ``C_H`` in ``P = C_H delta^1.5``, N/m^1.5.
    a_per_load_m:
        Semi-axis along x (rolling direction) under a load of 1 N, m;
        ``a(P) = a_per_load_m * P^(1/3)``.
    b_per_load_m:
        Semi-axis along y (lateral) under 1 N, m; ``b(P) = b_per_load_m * P^(1/3)``.
    e_star_pa:
        Contact modulus ``E*``, Pa.
    """

    c_hertz_n_per_m15: float
    a_per_load_m: float
    b_per_load_m: float
    e_star_pa: float

    def force_n(self, approach_m: float) -> float:
        """Normal force for an approach ``delta`` (m); zero when ``delta <= 0``."""
        if approach_m <= 0.0:
            return 0.0
        return self.c_hertz_n_per_m15 * approach_m**1.5

    def approach_m(self, force_n: float) -> float:
        """Approach ``delta`` (m) under a normal force (N >= 0)."""
        if force_n <= 0.0:
            return 0.0
        return (force_n / self.c_hertz_n_per_m15) ** (2.0 / 3.0)

    def semi_axes_m(self, force_n: float) -> tuple[float, float]:
        """Semi-axes ``(a, b)`` along x and y (m) under a normal force (N)."""
        scale = max(force_n, 0.0) ** (1.0 / 3.0)
        return self.a_per_load_m * scale, self.b_per_load_m * scale

    def peak_pressure_pa(self, force_n: float) -> float:
        """Hertz peak pressure ``p0 = 3 P / (2 pi a b)``, Pa."""
        a, b = self.semi_axes_m(force_n)
        if a <= 0.0:
            return 0.0
        return 3.0 * force_n / (2.0 * math.pi * a * b)


def contact_modulus_pa(e1_pa: float, nu1: float, e2_pa: float | None = None, nu2: float | None = None) -> float:
    """Contact modulus ``E*`` (Pa) with ``1/E* = (1-nu1^2)/E1 + (1-nu2^2)/E2`` (Johnson 1985, section 3.6)."""
    e2_pa = e1_pa if e2_pa is None else e2_pa
    nu2 = nu1 if nu2 is None else nu2
    return 1.0 / ((1.0 - nu1**2) / e1_pa + (1.0 - nu2**2) / e2_pa)


def _ratio_of_curvatures(m: float) -> float:
    """``A_min / A_maj`` as a function of the elliptic parameter ``m = e^2``."""
    k = ellipk(m)
    e = ellipe(m)
    return (e / (1.0 - m) - k) / (k - e)


def eccentricity_squared(curvature_ratio: float) -> float:
    """Solve ``A_min / A_maj = curvature_ratio`` (>= 1) for ``m = e^2`` of the patch."""
    if curvature_ratio < 1.0:
        raise ValueError("curvature_ratio must be >= 1 (larger over smaller curvature sum)")
    if curvature_ratio - 1.0 < 1e-9:
        return 0.0
    # The ratio rises monotonically from 1 (m -> 0) to infinity (m -> 1). Very
    # close to 1 the difference K - E cancels badly, so below m = 1e-5 the
    # ratio is taken as linear in m (its leading term), which is exact to O(m^2).
    lo = 1e-5
    ratio_lo = _ratio_of_curvatures(lo)
    if curvature_ratio <= ratio_lo:
        return lo * (curvature_ratio - 1.0) / (ratio_lo - 1.0)
    hi = 1.0 - 1e-15
    return brentq(lambda m: _ratio_of_curvatures(m) - curvature_ratio, lo, hi, xtol=1e-15, rtol=1e-14, maxiter=500)


def hertz_contact(curvature_x_per_m: float, curvature_y_per_m: float, e_star_pa: float) -> HertzContact:
    """Hertz constants from the relative curvatures of two bodies.

    Parameters
    ----------
    curvature_x_per_m, curvature_y_per_m:
        Sums of the principal curvatures of both bodies in the x-z and y-z
        planes, 1/m (``1/R_wheel + 1/R_rail`` in each plane; a flat or a
        straight generator contributes 0). Both must be > 0 (non-conforming).
    e_star_pa:
        Contact modulus ``E*``, Pa.
    """
    if curvature_x_per_m <= 0.0 or curvature_y_per_m <= 0.0:
        raise ValueError("both relative curvatures must be positive (non-conforming contact)")
    big_a_x = 0.5 * curvature_x_per_m  # Johnson's A and B are half the curvature sums
    big_b_y = 0.5 * curvature_y_per_m
    a_small, a_large = min(big_a_x, big_b_y), max(big_a_x, big_b_y)
    m = eccentricity_squared(a_large / a_small)
    load = 1.0  # N: constants are per unit load, scaled by P^(1/3)
    if m == 0.0:
        # Axisymmetric limit (Johnson eq. 4.22): a = (3 P R / 4 E*)^(1/3), R = 1/(2A).
        radius = 1.0 / (2.0 * a_small)
        a_major = (3.0 * load * radius / (4.0 * e_star_pa)) ** (1.0 / 3.0)
        b_minor = a_major
        approach = a_major**2 / radius
    else:
        k = float(ellipk(m))
        e = float(ellipe(m))
        # From A_maj = 3P/(2 pi a^3 E*) (K - E)/e^2 (p0 b / a^2 with p0 = 3P/2 pi a b):
        a_major = (3.0 * load * (k - e) / (2.0 * math.pi * e_star_pa * a_small * m)) ** (1.0 / 3.0)
        b_minor = a_major * math.sqrt(1.0 - m)
        approach = 3.0 * load * k / (2.0 * math.pi * a_major * e_star_pa)
    c_h = load / approach**1.5
    if big_a_x <= big_b_y:
        a_x, b_y = a_major, b_minor  # major axis along the smaller curvature (x)
    else:
        a_x, b_y = b_minor, a_major
    return HertzContact(c_hertz_n_per_m15=c_h, a_per_load_m=a_x, b_per_load_m=b_y, e_star_pa=e_star_pa)


def wheel_rail_hertz(
    wheel_radius_m: float,
    rail_crown_radius_m: float = RAIL_54E1_CROWN_RADIUS_M,
    young_modulus_pa: float = 210e9,
    poisson_ratio: float = 0.3,
) -> HertzContact:
    """Hertz constants of a wheel on a railhead (both steel of the same E, nu).

    The wheel is a cylinder of rolling radius ``wheel_radius_m`` in the x-z
    plane (its 1/40 tread conicity gives no transverse curvature); the rail
    is straight along x with the crown radius across (y-z plane).
    """
    e_star = contact_modulus_pa(young_modulus_pa, poisson_ratio)
    return hertz_contact(1.0 / wheel_radius_m, 1.0 / rail_crown_radius_m, e_star)

