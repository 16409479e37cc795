"""Benchmark of the hammer study: the two hammer examples, and the FRF path against a direct solve.

Goal (issue 2): a hammer test on ``paper-rig`` to 10 kHz under 30 s on the
project machine (2 cores). Figures, each in its own Python process (its own
peak RSS):

* per example: study wall time, time per progress phase, peak RSS, and the
  wall time divided by the machine baseline of ``bench/_common.py``;
* algorithmic baseline, on the rig example's model and frequency lines: the
  study's FRF path (modal analysis to 2 x fmax, complex-mode reduction of
  :mod:`railcorr.solvers.harmonic`, receptance at every line) against the
  direct sparse solve ``(K (1 + i eta) + i w C - w^2 M) u = f`` with one
  sparse LU per line (:func:`railcorr.solvers.harmonic.direct_receptance`).
  The direct solve is timed on ``DIRECT_LINES`` lines spread evenly over the
  band and its time per line is *extrapolated* to the full line count (its
  cost per line does not depend on the frequency: same sparsity, same
  factorisation). Reported: seconds per line of each, their ratio (direct /
  modal, including the modal path's one-off cost spread over the lines, and
  the marginal ratio with the receptance evaluation only), and the agreement
  of the two receptances on the sampled lines (|difference| over the largest
  |H| of the same output, outputs that do not respond left out). The agreement is checked with
  the modal damping ratio set to 0, because the direct equation has no
  modal damping term; the remaining difference is the truncation of the
  modes at 2 x fmax (partly compensated by the residual term).

Writes ``bench/results/solver_hammer.json``.
Usage: ``python bench/bench_solver_hammer.py`` (or ``./dev bench solver_hammer``).
"""

from __future__ import annotations

import sys

from _common import EXAMPLES, Report, ratio, run_child, run_study_example

EXAMPLE_NAMES = ["rig-hammer-type-3-x.json", "track-hammer-degraded-x.json"]
GOALS_S = {"rig-hammer-type-3-x.json": 30.0}
BASELINE_EXAMPLE = "rig-hammer-type-3-x.json"
#: Frequency lines solved directly (the rest is extrapolated per line).
DIRECT_LINES = 200

EXTRA = ('{"mode_count": result.summary["mode_count"], "peak_count": len(result.summary["peaks"]), '
         '"frequency_lines": int(result.item("frf").arrays["frequency_hz"].size), '
         '"impact_vs_modal_max_deviation": result.summary["impact_vs_modal_max_deviation"]}')

CHILD = r"""
import json, sys, time
import numpy as np
import scipy.sparse as sp
from railcorr.schema import parse_study
from railcorr.models import build_model
from railcorr.solvers.modal import modal_analysis
from railcorr.solvers.harmonic import direct_receptance, reduce_system
from railcorr.studies.hammer import DIRECTIONS, MODE_FMAX_FACTOR
study = parse_study(json.load(open(sys.argv[1])))
direct_lines = int(sys.argv[2])
model = build_model(study.model)
# The study's lines: spacing 1 / record length, from the first line to fmax.
T = study.record_duration_s
freq = np.arange(1, int(np.floor(study.fmax_hz * T)) + 1) / T
out_op = sp.vstack([model.readout_operator(d) for d in DIRECTIONS]).tocsr()
x_exc = float(np.asarray(model.positions_m)[study.excitation_position - 1])
in_op = model.displacement_operator([x_exc], study.direction, "head_top")
eta = float(model.loss_factor)
common = dict(K=model.K, M=model.M, C=model.C, residual=True)
t0 = time.perf_counter()
modal = modal_analysis(model, MODE_FMAX_FACTOR * study.fmax_hz)
t1 = time.perf_counter()
red = reduce_system(modal.frequency_hz, modal.shapes, out_op, in_op, loss_factor=eta,
                    modal_damping_ratio=study.modal_damping_ratio, **common)
t2 = time.perf_counter()
h_all = red.receptance_at(2j * np.pi * freq)
t3 = time.perf_counter()
pick = np.unique(np.linspace(0, freq.size - 1, direct_lines).round().astype(int))
sub = freq[pick]
t4 = time.perf_counter()
h_direct = direct_receptance(model.K, model.M, model.C, out_op, in_op, sub, eta)
t5 = time.perf_counter()
# Agreement: the same modal path without the modal damping the direct form lacks.
red0 = reduce_system(modal.frequency_hz, modal.shapes, out_op, in_op, loss_factor=eta, modal_damping_ratio=0.0, **common)
h0 = red0.receptance_at(2j * np.pi * sub)
scale = np.max(np.abs(h_direct), axis=-1, keepdims=True)  # per output row: its largest |H| over the lines
# Rows that do not respond (by symmetry, e.g. a vertical output under a
# longitudinal hit: |H| at round-off) carry no information: left out.
live = (scale > 1e-6 * scale.max())[:, 0, 0]
err = (np.abs(h0 - h_direct) / scale)[live]
n = freq.size
modal_total = t3 - t0
direct_per_line = (t5 - t4) / sub.size
print(json.dumps({
    "dof_count": int(model.n), "mode_count": int(modal.frequency_hz.size), "outputs": int(out_op.shape[0]),
    "frequency_lines": int(n), "direct_lines_solved": int(sub.size),
    "modal_path": {"modal_analysis_s": round(t1 - t0, 3), "reduction_s": round(t2 - t1, 3),
                   "receptance_all_lines_s": round(t3 - t2, 4), "total_s": round(modal_total, 3),
                   "per_line_s": modal_total / n, "marginal_per_line_s": (t3 - t2) / n},
    "direct": {"solved_lines_s": round(t5 - t4, 3), "per_line_s": direct_per_line,
               "extrapolated_all_lines_s": round(direct_per_line * n, 2)},
    "agreement_rows_compared": int(live.sum()),
    "agreement_max_error_over_row_peak": float(err.max()),
    "agreement_median_error_over_row_peak": float(np.median(err)),
}))
"""


def main() -> int:
    report = Report("solver_hammer", "hammer test on paper-rig to 10 kHz under 30 s")
    report.data["algorithmic_baseline"] = (
        f"direct sparse LU solve of (K(1+i eta) + i w C - w^2 M) u = f at {DIRECT_LINES} of the study's lines, "
        "extrapolated per line to all lines, vs the study's path (modal analysis to 2 fmax + complex-mode "
        "reduction + receptance at every line); ratio = direct / modal per line")
    # Warm-up, untimed (numba kernels from the cache, libraries into the page cache).
    run_child("import railcorr.studies.hammer, railcorr.solvers.impact, railcorr.post.frf")
    failed = False
    examples = {}
    for name in EXAMPLE_NAMES:
        row = run_study_example(name, EXTRA)
        if "error" in row:
            failed = True
        else:
            row["normalised_study_time"] = report.normalised(row["study_wall_time_s"])
            if name in GOALS_S:
                row["goal_s"] = GOALS_S[name]
                row["meets_goal"] = row["study_wall_time_s"] < GOALS_S[name]
                failed |= not row["meets_goal"]
        examples[name] = row
        print(name, row, flush=True)
    report.data["examples"] = examples
    base = run_child(CHILD, str(EXAMPLES / BASELINE_EXAMPLE), str(DIRECT_LINES))
    if "error" not in base:
        base["ratio_direct_to_modal_per_line"] = ratio(base["direct"]["per_line_s"], base["modal_path"]["per_line_s"], 2)
        base["ratio_direct_to_modal_marginal_per_line"] = ratio(
            base["direct"]["per_line_s"], base["modal_path"]["marginal_per_line_s"], 1)
        base["normalised_modal_path"] = report.normalised(base["modal_path"]["total_s"])
        base["normalised_direct_extrapolated"] = report.normalised(base["direct"]["extrapolated_all_lines_s"])
    else:
        failed = True
    report.data["frf_path_vs_direct"] = {"example": BASELINE_EXAMPLE, **base}
    print("FRF path vs direct:", base, flush=True)
    report.data["goal_met"] = not failed
    report.write()
    return 1 if failed else 0


if __name__ == "__main__":
    raise SystemExit(main())
