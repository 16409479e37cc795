"""Run every benchmark in bench/ and merge their figures into bench/results.json.

Each ``bench_*.py`` script is run in its own process (so peak memory is its
own) and writes ``bench/results/<name>.json`` with its raw figures, its
machine and algorithmic baselines (measured in the same run) and the ratios
to them; this script only collects them, records the load average around
the whole run, and adds a short ``summary`` of the goals and headline ratios.
Usage: ``./dev bench [NAME ...]`` (names without the ``bench_`` prefix).
"""

from __future__ import annotations

import json
import subprocess
import sys
import time
from pathlib import Path

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE))
from _common import load_average, machine  # noqa: E402


def main(argv: list[str]) -> int:
    scripts = sorted(HERE.glob("bench_*.py"))
    if argv:
        scripts = [s for s in scripts if s.stem.removeprefix("bench_") in argv]
    failures = []
    load_before = load_average()
    for script in scripts:
        print(f"== {script.name}", flush=True)
        started = time.perf_counter()
        rc = subprocess.call([sys.executable, str(script)], cwd=HERE.parent)
        print(f"   {script.name}: exit {rc} after {time.perf_counter() - started:.1f} s", flush=True)
        if rc:
            failures.append(script.name)
    merged = {
        "machine": machine(),
        "load_average_before": load_before,
        "load_average_after": load_average(),
        "benchmarks": {},
    }
    for path in sorted((HERE / "results").glob("*.json")):
        merged["benchmarks"][path.stem] = json.loads(path.read_text())
    merged["summary"] = summary(merged["benchmarks"])
    (HERE / "results.json").write_text(json.dumps(merged, indent=2) + "\n")
    print(f"wrote {HERE / 'results.json'}")
    return 1 if failures else 0


def summary(benchmarks: dict) -> dict:
    """Goals met and the headline ratios, picked from the per-benchmark files (None where absent)."""

    def get(*keys):
        node = benchmarks
        for key in keys:
            if not isinstance(node, dict) or key not in node:
                return None
            node = node[key]
        return node

    return {
        "goal_met": {name: data.get("goal_met") for name, data in benchmarks.items()},
        "machine_baseline_s": {name: get(name, "machine_baseline_before", "baseline_s") for name in benchmarks},
        "modal_speedup_vs_single_shift_eigsh": get("solver_modal", "cases", "track-type-II-2kHz", "speedup_vs_single_shift"),
        "modal_speedup_vs_single_shift_eigsh_5kHz": get(
            "solver_modal", "cases", "track-degraded-5kHz", "speedup_vs_single_shift"),
        "modal_max_relative_frequency_difference": get(
            "solver_modal", "cases", "track-type-II-2kHz", "single_shift_eigsh", "max_relative_frequency_difference"),
        "hammer_direct_to_modal_per_line": get("solver_hammer", "frf_path_vs_direct", "ratio_direct_to_modal_per_line"),
        "fastsim_numba_speedup_min": get("vehicle_track", "fastsim_numba_vs_numpy", "speedup_min"),
        "vehicle_study_over_plain_scipy_baseline": get("vehicle_baseline", "study_over_baseline"),
        "api_list_1000_over_health_sqlite": get(
            "api", "embedded", "latency_ratio_to_health_p50", "list_1000_runs_in_2_pages_of_500"),
        "api_frf_json_over_health_sqlite": get("api", "embedded", "latency_ratio_to_health_p50", "get_frf_json"),
        "queue_overhead_ratio_sqlite": get("api", "embedded", "queue", "queue_overhead_ratio"),
        "queue_overhead_ratio_postgres_redis": get("api", "team", "queue", "queue_overhead_ratio"),
        "load_50_clients_errors_sqlite": get("load", "embedded", "errors"),
        "load_50_clients_errors_postgres_redis": get("load", "team", "errors"),
        "load_p95_over_health_p95_sqlite": get("load", "embedded", "p95_ratio_to_health"),
        "load_p95_over_health_p95_postgres_redis": get("load", "team", "p95_ratio_to_health"),
        "solid_track_modal_cold_over_beam": get("solid", "cases", "track-modal", "solid_cold_over_beam"),
        "solid_track_modal_cached_over_beam": get("solid", "cases", "track-modal", "solid_cached_over_beam"),
        "solid_rig_hammer_cold_over_beam": get("solid", "cases", "rig-hammer", "solid_cold_over_beam"),
    }


if __name__ == "__main__":
    raise SystemExit(main(sys.argv[1:]))
