"""Benchmark of the vehicle-track studies: the two examples, wall time, peak memory, metres per second.

Goals (issue 3), on the project machine (2 cores) with numba's cache warm:
``vehicle-track-degraded.json`` under 60 s, ``constraint-comparison.json``
under 3 minutes. Each example runs in its own Python process (its own peak
resident memory); a first warm-up process compiles the numba kernels into
the cache so that the timed runs measure the solver, not the compiler.
Writes ``bench/results/vehicle_track.json``.
Usage: ``python bench/bench_vehicle_track.py`` (or ``./dev bench vehicle_track``).
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

HERE = Path(__file__).resolve().parent
ROOT = HERE.parent
EXAMPLES = ["vehicle-track-degraded.json", "constraint-comparison.json"]
GOALS_S = {"vehicle-track-degraded.json": 60.0, "constraint-comparison.json": 180.0}

WARM = r"""
from railcorr.solvers import _transient_kernels  # noqa: F401  (compiles or loads the cache)
from railcorr.contact import fastsim
fastsim(0.007, 0.005, 1e5, 1e-3)
"""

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
timeline = {}
for i, p in enumerate(phases):  # a comparison repeats the phases once per constraint: sum them
    end = phases[i + 1][1] if i + 1 < len(phases) else t1
    timeline[p[0]] = round(timeline.get(p[0], 0.0) + end - p[1], 3)
runs = len(getattr(study, "constraints", [None]))
metres = study.run_length_m * runs
stepping = timeline.get("time stepping", None)
print(json.dumps({
    "study_wall_time_s": round(t1 - t0, 3),
    "process_wall_time_s": round(t1 - started, 3),
    "peak_rss_mib": round(resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0, 1),
    "phases_s": timeline,
    "simulated_m": metres,
    "simulated_m_per_s": round(metres / (t1 - t0), 4),
    "time_step_s": study.time_step_s,
    "mode_fmax_hz": study.mode_fmax_hz,
}))
"""


def main() -> int:
    env = dict(os.environ)
    env.setdefault("NUMBA_CACHE_DIR", str(ROOT / ".cache" / "numba"))
    env.setdefault("OPENBLAS_NUM_THREADS", "1")
    subprocess.run([sys.executable, "-c", WARM], check=True, env=env, cwd=ROOT)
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
        goal = GOALS_S[name]
        figures["goal_s"] = goal
        figures["meets_goal"] = figures["study_wall_time_s"] < goal
        results[name] = figures
        print(name, json.dumps(figures))
    out = HERE / "results"
    out.mkdir(exist_ok=True)
    (out / "vehicle_track.json").write_text(json.dumps(results, indent=2))
    return 1 if failed else 0


if __name__ == "__main__":
    raise SystemExit(main())
