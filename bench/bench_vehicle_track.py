"""Benchmark of the vehicle-track studies, and of the numba FASTSIM kernel against plain NumPy.

Goals (issue 3), on the project machine (2 cores) with numba's cache warm:
``vehicle-track-degraded.json`` under 60 s, ``constraint-comparison.json``
under 3 minutes. Figures, each in its own Python process (its own peak RSS;
a first, untimed process loads the numba kernels so that the timed runs
measure the solver, not the compiler):

* per example: study wall time, time per progress phase, peak RSS, simulated
  metres per second, and the two normalised by the machine baseline of
  ``bench/_common.py`` (time / baseline; metres per baseline-time, i.e.
  metres per second x baseline seconds);
* algorithmic baseline: the numba kernel
  :func:`railcorr.contact.fastsim.fastsim_kernel` against a plain-NumPy
  FASTSIM written here (:data:`NUMPY_FASTSIM`: the same discretisation,
  vectorised across the strips, a Python loop along the rolling direction)
  on the transient solver's grid (``ContactParameters``: 32 x 16 cells), for a few creepage cases
  from nearly all-adhesion to full sliding. Reported: time per call of each,
  their ratio, and the largest relative difference of Fx, Fy and the
  frictional power (round-off level: both follow the same arithmetic).

Writes ``bench/results/vehicle_track.json``.
Usage: ``python bench/bench_vehicle_track.py`` (or ``./dev bench vehicle_track``).
"""

from __future__ import annotations

import os
import sys
import tempfile

from _common import Report, ratio, run_child, run_study_example

EXAMPLE_NAMES = ["vehicle-track-degraded.json", "constraint-comparison.json"]
GOALS_S = {"vehicle-track-degraded.json": 60.0, "constraint-comparison.json": 180.0}

WARM = r"""
from railcorr.solvers import _transient_kernels  # noqa: F401  (compiles or loads the cache)
from railcorr.contact import fastsim
fastsim(0.007, 0.005, 1e5, 1e-3)
"""

EXTRA = ('{"simulated_m": study.run_length_m * len(getattr(study, "constraints", [None])), '
         '"simulated_m_per_s": round(study.run_length_m * len(getattr(study, "constraints", [None])) / (t1 - t0), 4), '
         '"time_step_s": study.time_step_s, "mode_fmax_hz": study.mode_fmax_hz}')

# FASTSIM in plain NumPy, written from Kalker (1982) and the conventions of
# railcorr.contact.fastsim: parabolic pressure at the cell centres scaled to
# sum to N; along each strip (leading edge x = +a(y) first) the traction
# grows by -w step / L with w the rigid slip at the step's midpoint and is
# clamped to mu p_z; slip velocity V L / step (p - p_trial); power density
# -p_mean . s, plus the energy L |p_last|^2 / 2 released behind the last cell.
NUMPY_FASTSIM = r"""
import numpy as np
def fastsim_numpy(a, b, normal, mu, xi, eta, phi, speed, g, c11, c22, c23, nx, ny):
    c = np.sqrt(a * b)
    l1 = 8.0 * a / (3.0 * g * c11)
    l2 = 8.0 * a / (3.0 * g * c22)
    l3 = np.pi * a * np.sqrt(a / b) / (4.0 * g * c23)
    norm = np.sqrt(xi * xi + eta * eta + (c * phi) ** 2)
    flex = (abs(xi) * l1 + abs(eta) * l2 + c * abs(phi) * l3) / norm if norm > 0 else l1
    dy = 2.0 * b / ny
    y = -b + (np.arange(ny) + 0.5) * dy                      # strip centres (ny,)
    half = a * np.sqrt(np.clip(1.0 - (y / b) ** 2, 0.0, None))
    dx = 2.0 * half / nx
    area = dx * dy
    x = half[:, None] - (np.arange(nx)[None, :] + 0.5) * dx[:, None]   # (ny, nx)
    pz = np.clip(1.0 - (x / a) ** 2 - (y[:, None] / b) ** 2, 0.0, None)
    pz *= normal / np.sum(pz * area[:, None])
    px_prev = np.zeros(ny); py_prev = np.zeros(ny)
    fx = fy = power = 0.0
    wx = xi - phi * y
    for i in range(nx):
        step = 0.5 * dx if i == 0 else dx
        wy = eta + phi * (x[:, i] + 0.5 * step)
        tx = px_prev - wx * step / flex
        ty = py_prev - wy * step / flex
        mag = np.hypot(tx, ty)
        bound = mu * pz[:, i]
        slip = mag > bound
        f = np.where(slip, bound / np.where(mag > 0, mag, 1.0), 1.0)
        nxv, nyv = tx * f, ty * f
        sx = np.where(slip, speed * flex / step * (nxv - tx), 0.0)
        sy = np.where(slip, speed * flex / step * (nyv - ty), 0.0)
        dens = -(0.5 * (nxv + px_prev) * sx + 0.5 * (nyv + py_prev) * sy)
        fx += np.sum(nxv * area); fy += np.sum(nyv * area)
        power += np.sum(dens * step) * dy
        px_prev, py_prev = nxv, nyv
    power += np.sum(0.5 * flex * (px_prev ** 2 + py_prev ** 2)) * speed * dy
    return fx, fy, power
"""

CHILD = NUMPY_FASTSIM + r"""
import json, time
from railcorr.contact.fastsim import fastsim_kernel
from railcorr.contact.kalker import kalker_coefficients
from railcorr.solvers.transient import ContactParameters
nx, ny = ContactParameters.grid_nx, ContactParameters.grid_ny
# A wheel-rail patch of the paper's scale (semi-axes mm, load ~ 100 kN),
# creepages from the linear range to full sliding, with and without spin.
a, b, normal, mu, g, nu, speed = 6.0e-3, 4.5e-3, 1.0e5, 0.4, 210e9 / 2.6, 0.3, 140 / 3.6
c11, c22, c23 = kalker_coefficients(a / b, nu)
cases = {"xi=-1e-4": (-1e-4, 0.0, 0.0), "xi=-1e-3, spin 0.1/m": (-1e-3, 0.0, 0.1),
         "xi=-3e-3, eta=1e-3, spin 0.5/m": (-3e-3, 1e-3, 0.5), "xi=-2e-2 (sliding)": (-2e-2, 0.0, 0.0)}
shape = (ny, nx)
bufs = [np.zeros(shape) for _ in range(7)] + [np.zeros(ny), np.zeros(ny), np.zeros(shape)]
def numba_call(xi, eta, phi):
    px, py, pz, sx, sy, cx, cy, area, rel, dens = bufs
    return fastsim_kernel(a, b, normal, mu, xi, eta, phi, speed, g, c11, c22, c23,
                          px, py, pz, sx, sy, cx, cy, area, rel, dens)
def per_call(fn, calls):
    fn()  # warm (numba: loads the compiled kernel)
    best = np.inf
    for _ in range(3):  # best of 3 batches
        t0 = time.perf_counter()
        for _ in range(calls):
            fn()
        best = min(best, (time.perf_counter() - t0) / calls)
    return best
rows = {}
for name, (xi, eta, phi) in cases.items():
    ref = fastsim_numpy(a, b, normal, mu, xi, eta, phi, speed, g, c11, c22, c23, nx, ny)
    fast = numba_call(xi, eta, phi)
    diff = [abs(u - v) / max(abs(v), 1e-30) for u, v in zip(fast, ref)]
    t_numba = per_call(lambda: numba_call(xi, eta, phi), 2000)
    t_numpy = per_call(lambda: fastsim_numpy(a, b, normal, mu, xi, eta, phi, speed, g, c11, c22, c23, nx, ny), 50)
    rows[name] = {"fx_n": fast[0], "fy_n": fast[1], "power_w": fast[2],
                  "max_relative_difference_fx_fy_power": max(d for d, v in zip(diff, ref) if abs(v) > 1e-9 * normal) ,
                  "numba_per_call_s": t_numba, "numpy_per_call_s": t_numpy, "speedup": round(t_numpy / t_numba, 1)}
print(json.dumps({"grid_nx": nx, "grid_ny": ny, "cases": rows}))
"""


def main() -> int:
    report = Report("vehicle_track", "vehicle-track-degraded.json under 60 s; constraint-comparison.json under 3 min")
    report.data["algorithmic_baseline"] = (
        "numba FASTSIM kernel vs a plain-NumPy FASTSIM (same discretisation, vectorised across strips) "
        "on the transient solver's grid; speedup = NumPy time per call / numba time per call")
    # the modal-reduction cache of this run: a temporary folder, empty, so the
    # examples are timed cold (modal analysis included), as a first run is
    os.environ["RAILCORR_CACHE_DIR"] = tempfile.mkdtemp(prefix="railcorr-bench-cache-")
    run_child(WARM + "\nprint('{}')")  # untimed: compile or load the numba kernels
    failed = False
    examples = {}
    for name in EXAMPLE_NAMES:
        row = run_study_example(name, EXTRA)
        if "error" in row:
            failed = True
        else:
            goal = GOALS_S[name]
            row["goal_s"] = goal
            row["meets_goal"] = row["study_wall_time_s"] < goal
            failed |= not row["meets_goal"]
            row["normalised_study_time"] = report.normalised(row["study_wall_time_s"])
            # metres per baseline-time: (m/s) x (baseline s), comparable across machines.
            base = report.baseline_s
            row["simulated_m_per_baseline_time"] = None if base is None else round(row["simulated_m_per_s"] * base, 5)
        examples[name] = row
        print(name, row, flush=True)
    report.data["examples"] = examples
    kernel = run_child(CHILD)
    if "error" in kernel:
        failed = True
    else:
        speedups = [c["speedup"] for c in kernel["cases"].values()]
        kernel["speedup_min"] = min(speedups)
        kernel["speedup_max"] = max(speedups)
        kernel["max_relative_force_difference"] = max(
            c["max_relative_difference_fx_fy_power"] for c in kernel["cases"].values())
        kernel["numba_per_call_normalised"] = report.normalised(
            max(c["numba_per_call_s"] for c in kernel["cases"].values()), 9)
    report.data["fastsim_numba_vs_numpy"] = kernel
    print("FASTSIM numba vs NumPy:", kernel, flush=True)
    report.data["goal_met"] = not failed
    report.write()
    return 1 if failed else 0


if __name__ == "__main__":
    raise SystemExit(main())
