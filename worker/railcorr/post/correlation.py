"""Comparison of a measurement with a simulation: MAC, FRAC and paired peaks.

* MAC, the modal assurance criterion (Allemang & Brown 1982; Ewins,
  *Modal Testing* (2000), 8.3.2) between two real or complex shape vectors:
  ``|a^H b|^2 / ((a^H a)(b^H b))``, 1 for proportional shapes, 0 for
  orthogonal ones. Here: the measured ODS at each peak (paper Eq. 3) against
  the simulated mode shapes at the same positions and direction.
* FRAC, the frequency response assurance criterion (Heylen, Lammens & Sas,
  *Modal Analysis Theory and Testing* (1997), 4.5): the same formula between
  a measured and a simulated FRF of one response over the frequency lines,
  i.e. how alike the two curves are in shape, level included in phase.
* Paired peaks: each measured peak frequency with the nearest simulated one
  (within a relative tolerance), and their difference.
"""

from __future__ import annotations

from typing import Sequence

import numpy as np

__all__ = ["mac", "mac_matrix", "frac", "pair_peaks", "compare_measurement"]


def mac(a: np.ndarray, b: np.ndarray) -> float:
    """MAC of two shape vectors (real or complex), in [0, 1]; 0 if either is zero."""
    a = np.asarray(a).ravel()
    b = np.asarray(b).ravel()
    if a.shape != b.shape:
        raise ValueError(f"mac: shapes differ ({a.shape} vs {b.shape})")
    den = float(np.real(np.vdot(a, a)) * np.real(np.vdot(b, b)))
    return float(abs(np.vdot(a, b)) ** 2 / den) if den > 0 else 0.0


def mac_matrix(shapes_a: np.ndarray, shapes_b: np.ndarray) -> np.ndarray:
    """MAC of every row of ``shapes_a`` (na, p) with every row of ``shapes_b`` (nb, p): (na, nb)."""
    A = np.atleast_2d(np.asarray(shapes_a))
    B = np.atleast_2d(np.asarray(shapes_b))
    if A.shape[1] != B.shape[1]:
        raise ValueError(f"mac_matrix: {A.shape[1]} vs {B.shape[1]} positions")
    cross = np.abs(np.conj(A) @ B.T) ** 2
    na = np.real(np.sum(np.conj(A) * A, axis=1))
    nb = np.real(np.sum(np.conj(B) * B, axis=1))
    den = np.outer(na, nb)
    with np.errstate(invalid="ignore", divide="ignore"):
        out = np.where(den > 0, cross / den, 0.0)
    return out


def frac(measured: np.ndarray, simulated: np.ndarray) -> np.ndarray:
    """FRAC per response row: (r,) for FRFs (r, nf) on the same frequency lines."""
    X = np.atleast_2d(np.asarray(measured))
    Y = np.atleast_2d(np.asarray(simulated))
    if X.shape != Y.shape:
        raise ValueError(f"frac: shapes differ ({X.shape} vs {Y.shape}); interpolate to common lines first")
    num = np.abs(np.sum(np.conj(X) * Y, axis=1)) ** 2
    den = np.real(np.sum(np.conj(X) * X, axis=1)) * np.real(np.sum(np.conj(Y) * Y, axis=1))
    with np.errstate(invalid="ignore", divide="ignore"):
        return np.where(den > 0, num / den, 0.0)


def pair_peaks(measured_hz: Sequence[float], simulated_hz: Sequence[float], rel_tol: float = 0.1) -> list[dict]:
    """Pair each measured peak with the nearest simulated one within ``rel_tol`` (relative).

    Each simulated peak is used at most once (closest pairs first). Returns
    ``[{"measured_hz", "simulated_hz", "difference_hz", "relative_difference"}]``
    in ascending measured frequency; unpaired measured peaks have
    ``simulated_hz = None``.
    """
    m = np.asarray(list(measured_hz), float)
    s = np.asarray(list(simulated_hz), float)
    candidates = sorted(
        ((abs(mi - sj) / mi, i, j) for i, mi in enumerate(m) for j, sj in enumerate(s) if mi > 0 and abs(mi - sj) <= rel_tol * mi),
    )
    used_m: dict[int, int] = {}
    used_s: set[int] = set()
    for _, i, j in candidates:
        if i in used_m or j in used_s:
            continue
        used_m[i] = j
        used_s.add(j)
    out = []
    for i in np.argsort(m):
        j = used_m.get(int(i))
        row = {"measured_hz": float(m[i]), "simulated_hz": None, "difference_hz": None, "relative_difference": None}
        if j is not None:
            row.update(simulated_hz=float(s[j]), difference_hz=float(s[j] - m[i]), relative_difference=float((s[j] - m[i]) / m[i]))
        out.append(row)
    return out


def compare_measurement(measured_frf, simulated_frf, simulated_modes=None, measured_peaks_hz=(), rel_tol: float = 0.1,
                        min_coherence: float = 0.8) -> dict:
    """Correlation of a measured ``frf`` item with a simulated run's items (``frf`` and ``modes``).

    * FRAC per response row present in both (same position and direction),
      over the measured lines inside the simulated band whose coherence is
      at least ``min_coherence`` (at low frequency a receptance estimate is
      accelerance noise times 1 / w^2 and would dominate the sum), the
      simulated FRF interpolated onto them (real and imaginary parts);
    * the measured peaks paired with the simulated modes (or, without a
      modes item, with nothing), and for each the MAC of the measured ODS
      (paper Eq. 3: Im H over the positions in the excited direction) with
      every simulated mode shape in that direction: the best match and the
      paired mode's value.
    """
    fm = np.asarray(measured_frf.arrays["frequency_hz"], float)
    fs = np.asarray(simulated_frf.arrays["frequency_hz"], float)
    hm = np.atleast_2d(np.asarray(measured_frf.arrays["receptance_m_per_n"]))
    hs = np.atleast_2d(np.asarray(simulated_frf.arrays["receptance_m_per_n"]))
    key = lambda r: (int(r.get("position", 0)), str(r.get("direction", "")))  # noqa: E731
    sim_rows = {key(r): i for i, r in enumerate(simulated_frf.meta.get("rows") or [])}
    band = (fm >= fs[0]) & (fm <= fs[-1])
    coh = measured_frf.arrays.get("coherence")
    coh = np.ones(hm.shape) if coh is None else np.atleast_2d(np.asarray(coh, float))
    out_rows = []
    for i, r in enumerate(measured_frf.meta.get("rows") or []):
        j = sim_rows.get(key(r))
        lines = band & (coh[i] >= min_coherence)
        if j is None or lines.sum() < 2:
            continue
        sim = np.interp(fm[lines], fs, hs[j].real) + 1j * np.interp(fm[lines], fs, hs[j].imag)
        out_rows.append({"position": key(r)[0], "direction": key(r)[1], "frac": float(frac(hm[i, lines], sim)[0]),
                         "lines": int(lines.sum())})
    result = {"frac": out_rows, "band_hz": [float(fm[band][0]), float(fm[band][-1])] if band.any() else None,
              "min_coherence": float(min_coherence)}
    if simulated_modes is None:
        result["paired_peaks"] = pair_peaks(measured_peaks_hz, [], rel_tol)
        return result
    mf = np.asarray(simulated_modes.arrays["frequency_hz"], float)
    shapes = np.asarray(simulated_modes.arrays["shapes"], float)  # (modes, positions, 3)
    positions = np.asarray(simulated_modes.arrays["positions_m"], float)
    ref = measured_frf.meta.get("reference") or {}
    axis = "xyz".index(str(ref.get("direction", "x")))
    block = [(i, r) for i, r in enumerate(measured_frf.meta.get("rows") or []) if key(r)[1] == "xyz"[axis]
             and 1 <= key(r)[0] <= positions.size]
    pairs = pair_peaks(measured_peaks_hz, mf, rel_tol)
    if block:
        idx = [i for i, _ in block]
        pos = [key(r)[0] - 1 for _, r in block]
        modes_at = shapes[:, pos, axis]
        for row in pairs:
            ods = np.array([np.interp(row["measured_hz"], fm, hm[i].imag) for i in idx])
            macs = mac_matrix(ods[None, :], modes_at)[0]
            best = int(np.argmax(macs))
            row["best_mac"] = float(macs[best])
            row["best_mac_mode_hz"] = float(mf[best])
            if row["simulated_hz"] is not None:
                row["paired_mac"] = float(macs[int(np.argmin(np.abs(mf - row["simulated_hz"])))])
    result["paired_peaks"] = pairs
    return result
