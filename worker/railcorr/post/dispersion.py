"""Wavenumber-frequency (dispersion) points of a free rail from its FRF peaks.

Paper section 4.1.1 (Fig. 11): on a free rail of length L the resonances of
one wave type form a series; the N-th of them has (approximately) N half
wavelengths along the rail, so its wavenumber is ``k = N pi / L`` (rad/m),
and the points ``(k, f_N)`` sample that wave's dispersion curve. For the
free-free rod this is exact: ``f_N = N c / (2 L)`` gives ``f = c k / (2 pi)``
with ``c = sqrt(E / rho)`` (longitudinal wave speed). For bending waves of a
free-free beam the N-th flexible mode has ``k_N L ~ (N + 1/2) pi`` (Euler-
Bernoulli), so ``N pi / L`` under-estimates k at small N; this is the paper's
convention and it is kept, with ``first_number`` available to shift N.

N is counted in ascending frequency within each family (direction or mode
family), starting at ``first_number`` (default 1).
"""

from __future__ import annotations

from typing import Iterable, Sequence

import numpy as np

__all__ = ["dispersion_points", "dispersion_by_family"]


def dispersion_points(
    peak_frequency_hz: Sequence[float], rail_length_m: float, first_number: int = 1
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(N, k in rad/m, f in Hz) for one series of resonances, sorted by frequency."""
    if rail_length_m <= 0.0:
        raise ValueError("rail_length_m must be positive")
    f = np.sort(np.asarray(list(peak_frequency_hz), dtype=float))
    number = np.arange(first_number, first_number + f.size)
    return number, number * np.pi / rail_length_m, f


def dispersion_by_family(
    peaks: Iterable[dict], rail_length_m: float, key: str = "family", first_number: int = 1
) -> list[dict]:
    """Dispersion points for every group of peaks sharing ``peak[key]``.

    ``peaks`` are dicts with ``frequency_hz`` and ``key`` (e.g. the peak
    tables of the hammer study: ``family`` of the matched mode, or
    ``direction``). Returns ``[{"family", "number", "wavenumber_rad_per_m",
    "frequency_hz"}]`` in order of first appearance of each group.
    """
    groups: dict[str, list[float]] = {}
    for p in peaks:
        groups.setdefault(str(p.get(key)), []).append(float(p["frequency_hz"]))
    out = []
    for name, freqs in groups.items():
        number, k, f = dispersion_points(sorted(set(freqs)), rail_length_m, first_number)
        out.append(
            {
                key: name,
                "number": number.tolist(),
                "wavenumber_rad_per_m": k.tolist(),
                "frequency_hz": f.tolist(),
            }
        )
    return out
