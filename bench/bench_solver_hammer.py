"""Benchmark of the hammer study: the two hammer examples, wall time and peak memory.

Goal (issue 2): a hammer test on ``paper-rig`` to 10 kHz under 30 s on the
project machine (2 cores). Each example runs in its own Python process so
that its peak resident memory is its own; the time spent in each progress
phase is recorded too. Writes ``bench/results/solver_hammer.json``.
Usage: ``python bench/bench_solver_hammer.py`` (or ``./dev bench solver_hammer``).
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

HERE = Path(__file__).resolve().parent
ROOT = HERE.parent
EXAMPLES = ["rig-hammer-type-3-x.json", "track-hammer-degraded-x.json"]
GOALS_S = {"rig-hammer-type-3-x.json": 30.0}

CHILD = r"""
import json, resource, sys, time
started = time.perf_counter()
from railcorr.schema import parse_study
from railcorr.studies import run_study
study = parse_study(json.load(open(sys.argv[1])))
phases = []
def progress(fraction, phase):
    if not phases or phases[-1][0] != phase:
        phases.append([phase, time.perf_counter()])
t0 = time.perf_counter()
result = run_study(study, progress=progress)
t1 = time.perf_counter()
timeline = {p[0]: round((phases[i + 1][1] if i + 1 < len(phases) else t1) - p[1], 3) for i, p in enumerate(phases)}
print(json.dumps({
    "study_wall_time_s": round(t1 - t0, 3),
    "process_wall_time_s": round(t1 - started, 3),
    "peak_rss_mib": round(resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0, 1),
    "phases_s": timeline,
    "mode_count": result.summary["mode_count"],
    "peak_count": len(result.summary["peaks"]),
    "frequency_lines": int(result.item("frf").arrays["frequency_hz"].size),
    "impact_vs_modal_max_deviation": result.summary["impact_vs_modal_max_deviation"],
}))
"""


def main() -> int:
    env = dict(os.environ)
    env.setdefault("NUMBA_CACHE_DIR", str(ROOT / ".cache" / "numba"))
    env.setdefault("OPENBLAS_NUM_THREADS", "1")
    results = {}
    failed = False
    for name in EXAMPLES:
        proc = subprocess.run(
            [sys.executable, "-c", CHILD, str(ROOT / "examples" / name)],
            capture_output=True, text=True, env=env, cwd=ROOT,
        )
        if proc.returncode:
            print(proc.stderr, file=sys.stderr)
            results[name] = {"error": proc.stderr[-2000:]}
            failed = True
            continue
        figures = json.loads(proc.stdout.strip().splitlines()[-1])
        goal = GOALS_S.get(name)
        if goal is not None:
            figures["goal_s"] = goal
            figures["meets_goal"] = figures["study_wall_time_s"] < goal
        results[name] = figures
        print(name, json.dumps(figures))
    out = HERE / "results"
    out.mkdir(exist_ok=True)
    (out / "solver_hammer.json").write_text(json.dumps(results, indent=2))
    return 1 if failed else 0


if __name__ == "__main__":
    raise SystemExit(main())
