"""Closed-form natural frequencies used to verify the FE core (tests and docs/validation.md).

All in SI units; frequencies in Hz. Sources:

* rod: f_n = n c / (2 L), c = sqrt(E / rho) (free-free or fixed-fixed);
* Euler-Bernoulli beam: f_n = (beta_n L)^2 / (2 pi L^2) sqrt(E I / (rho A)),
  with beta_n L = n pi (simply supported) or the roots of
  cos(bL) cosh(bL) = 1 (free-free; Blevins, Formulas for Natural Frequency
  and Mode Shape, table 8-1);
* Timoshenko beam, simply supported: the two-spectrum frequency equation for
  w = W sin(a x), psi = Psi cos(a x), a = n pi / L (Timoshenko 1921; Han,
  Benaroya & Wei, J. Sound Vib. 225, 1999, eq. 44):
  (kGA a^2 - rho A w^2)(EI a^2 + kGA - rho I w^2) = (kGA a)^2;
* beam on a Winkler foundation of modulus k (N/m per m), simply supported:
  w^2 = (E I a^4 + k) / (rho A); its uniform (cut-on) frequency sqrt(k / (rho A)) / 2 pi.
"""

from __future__ import annotations

import numpy as np
from scipy.optimize import brentq


def rod_hz(n, length_m, young_pa, density):
    return np.asarray(n) * np.sqrt(young_pa / density) / (2.0 * length_m)


def free_free_beta_l(count: int) -> np.ndarray:
    """Roots of cos(x) cosh(x) = 1, x > 0 (4.7300, 7.8532, ...)."""
    f = lambda x: np.cos(x) * np.cosh(x) - 1.0
    return np.array([brentq(f, (n + 0.5) * np.pi - 0.5, (n + 0.5) * np.pi + 0.5) for n in range(1, count + 1)])


def euler_bernoulli_hz(beta_l, length_m, young_pa, second_moment_m4, density, area_m2):
    bl = np.asarray(beta_l, float)
    return bl**2 / (2 * np.pi * length_m**2) * np.sqrt(young_pa * second_moment_m4 / (density * area_m2))


def timoshenko_ss_hz(n, length_m, young_pa, shear_pa, density, area_m2, second_moment_m4, shear_area_m2):
    """Lower-spectrum frequencies of a simply supported Timoshenko beam, Hz."""
    a = np.asarray(n, float) * np.pi / length_m
    EI, kGA = young_pa * second_moment_m4, shear_pa * shear_area_m2
    rA, rI = density * area_m2, density * second_moment_m4
    # (kGA a^2 - rA x)(EI a^2 + kGA - rI x) - (kGA a)^2 = 0, x = w^2.
    qa = rA * rI
    qb = -(rA * (EI * a**2 + kGA) + rI * kGA * a**2)
    qc = kGA * a**2 * (EI * a**2 + kGA) - (kGA * a) ** 2
    x = (-qb - np.sqrt(qb**2 - 4 * qa * qc)) / (2 * qa)
    return np.sqrt(x) / (2 * np.pi)


def winkler_ss_hz(n, length_m, young_pa, second_moment_m4, density, area_m2, foundation_n_per_m2):
    a = np.asarray(n, float) * np.pi / length_m
    return np.sqrt((young_pa * second_moment_m4 * a**4 + foundation_n_per_m2) / (density * area_m2)) / (2 * np.pi)
