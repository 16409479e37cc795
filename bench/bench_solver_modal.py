"""Benchmark of modal analysis: paper-track to 2 kHz and paper-rig to 10 kHz, against baselines.

Goal (issue 2): modal analysis of ``paper-track`` to 2 kHz under 10 s
(build + solve) on the project machine (2 cores, one BLAS thread).

Figures per case, each case in its own Python process (its own peak RSS):
model assembly and eigen-solution times, mode count, Sturm count check, peak
RSS. Two baselines measured in the same run:

* machine: every time is also given divided by the machine baseline of
  ``bench/_common.py`` (normalised time);
* algorithm (paper-track cases): our spectrum-sliced shift-invert Lanczos
  (:func:`railcorr.solvers.modal.modal_analysis`) against one plain call of
  :func:`scipy.sparse.linalg.eigsh` with a single shift, asked for the same
  number of eigenpairs (the Sturm count below ``fmax``, rigid-body modes
  included) on the same K and M, with the same start vector and tolerance.
  Reported: the speed-up (plain / sliced; also with the plain call charged
  for the Sturm count that tells it k, which our time includes and a plain
  call could not do without) and the largest relative
  difference of the elastic frequencies, which should be at the level of the
  eigen-solver tolerance.

Writes ``bench/results/solver_modal.json``.
Usage: ``python bench/bench_solver_modal.py`` (or ``./dev bench solver_modal``).
"""

from __future__ import annotations

import json
import sys

from _common import Report, ratio, run_child

CASES = {
    # name: (model spec, fmax Hz, goal s or None, run the single-shift baseline)
    "track-type-II-2kHz": ({"preset": "paper-track", "longitudinal": "type-II"}, 2000.0, 10.0, True),
    "track-degraded-2kHz": ({"preset": "paper-track", "longitudinal": "degraded"}, 2000.0, 10.0, True),
    # The schema's limit for the track: twice the modes, where slicing pays off.
    "track-degraded-5kHz": ({"preset": "paper-track", "longitudinal": "degraded"}, 5000.0, None, True),
    "rig-type-1-10kHz": ({"preset": "paper-rig", "constraint": 1}, 10000.0, None, False),
    "rig-type-3-10kHz": ({"preset": "paper-rig", "constraint": 3}, 10000.0, None, False),
}

CHILD = r"""
import json, resource, sys, time
import numpy as np
import scipy.sparse.linalg as spla
t_start = time.perf_counter()
from railcorr.schema import ModalStudy
from railcorr.models import build_model
from railcorr.solvers.modal import RIGID_BODY_HZ, modal_analysis, sturm_count
spec, fmax, baseline = json.loads(sys.argv[1]), float(sys.argv[2]), sys.argv[3] == "1"
study = ModalStudy(model=spec, fmax_hz=fmax)
t0 = time.perf_counter()
model = build_model(study.model)
t1 = time.perf_counter()
result = modal_analysis(model, fmax)
t2 = time.perf_counter()
row = {
    "dof_count": int(model.n),
    "mode_count": int(result.frequency_hz.size),
    "family_counts": result.family_counts(),
    "count_check": result.count_check,
    "build_s": round(t1 - t0, 3),
    "modal_s": round(t2 - t1, 3),
    "total_s": round(t2 - t0, 3),
    "process_s": round(t2 - t_start, 3),
    "peak_rss_mib": round(resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0, 1),
}
if baseline:
    # The same request in one go: every eigenpair below fmax (rigid-body ones
    # too, which is what the Sturm count counts), nearest the same slightly
    # negative shift, same start vector and tolerance as the sliced solver.
    k = result.count_check.get("sturm") or (result.frequency_hz.size + result.rigid_body_count)
    n = model.n
    v0 = np.random.default_rng(12345).standard_normal(n)
    sigma = -((2 * np.pi * 1.0) ** 2)
    t3 = time.perf_counter()
    vals = spla.eigsh(model.K, k=int(k), M=model.M, sigma=sigma, which="LM", v0=v0, tol=1e-10,
                      return_eigenvectors=True)[0]
    t4 = time.perf_counter()
    # A plain call needs k in advance: in practice that is one Sturm count
    # (an LDL^T of K - lambda_max M), which our modal_s already contains.
    sturm_count(model.K, model.M, (2 * np.pi * fmax) ** 2)
    t5 = time.perf_counter()
    f = np.sort(np.sqrt(np.clip(vals, 0.0, None)) / (2 * np.pi))
    f = f[f >= RIGID_BODY_HZ]
    ours = result.frequency_hz
    same = f.size == ours.size
    row["single_shift_eigsh"] = {
        "eigenpairs_requested": int(k),
        "modal_s": round(t4 - t3, 3),
        "sturm_count_s": round(t5 - t4, 3),
        "modal_plus_sturm_count_s": round(t5 - t3, 3),
        "elastic_modes_found": int(f.size),
        "same_mode_count": bool(same),
        "max_relative_frequency_difference": float(np.max(np.abs(f - ours) / ours)) if same else None,
        "peak_rss_mib_after": round(resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0, 1),
    }
print(json.dumps(row))
"""


def main() -> int:
    report = Report("solver_modal", "paper-track modal analysis to 2 kHz under 10 s (build + solve)")
    report.data["algorithmic_baseline"] = (
        "scipy.sparse.linalg.eigsh(K, k=<Sturm count>, M=M, sigma=-(2 pi 1 Hz)^2, v0, tol=1e-10): one shift, "
        "all modes at once, same problem; speedup = its time / our sliced modal_analysis time")
    report.data["cases"] = {}
    # Warm-up, untimed: loads the libraries from disk into the page cache.
    run_child(CHILD, json.dumps({"preset": "paper-rig", "constraint": 3}), "500", "0")
    ok = True
    for name, (spec, fmax, goal, baseline) in CASES.items():
        row = run_child(CHILD, json.dumps(spec), str(fmax), "1" if baseline else "0")
        row.update(model=spec, fmax_hz=fmax)
        if "error" in row:
            ok = False
            report.data["cases"][name] = row
            continue
        row["normalised_total"] = report.normalised(row["total_s"])
        row["normalised_modal"] = report.normalised(row["modal_s"])
        if goal is not None:
            row["goal_s"] = goal
            row["meets_goal"] = row["total_s"] < goal
            ok &= row["meets_goal"]
        if baseline:
            plain = row["single_shift_eigsh"]
            plain["normalised_modal"] = report.normalised(plain["modal_s"])
            row["speedup_vs_single_shift"] = ratio(plain["modal_s"], row["modal_s"], 2)
            # Fairer: the plain call only works when told k, which costs a Sturm count.
            row["speedup_vs_single_shift_with_sturm_count"] = ratio(plain["modal_plus_sturm_count_s"], row["modal_s"], 2)
        report.data["cases"][name] = row
        extra = (f", single-shift eigsh {row['single_shift_eigsh']['modal_s']} s "
                 f"(speed-up {row['speedup_vs_single_shift']}, max rel. freq. diff "
                 f"{row['single_shift_eigsh']['max_relative_frequency_difference']})") if baseline else ""
        print(f"{name}: {row['dof_count']} dofs, {row['mode_count']} modes, build {row['build_s']} s, "
              f"modal {row['modal_s']} s, peak RSS {row['peak_rss_mib']} MiB{extra}", flush=True)
    report.data["goal_met"] = ok
    report.write()
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())
