"""Print the headline figures of ``bench/results.json`` as Markdown tables (for docs/benchmarks.md).

Usage: ``.venv/bin/python bench/report_table.py`` after ``./dev bench``.
Times in seconds; "norm." columns are times divided by the machine baseline
of the same benchmark run (dimensionless).
"""

from __future__ import annotations

import json
import sys
from pathlib import Path

HERE = Path(__file__).resolve().parent


def main() -> int:
    data = json.loads((HERE / "results.json").read_text())
    b = data["benchmarks"]
    m = data["machine"]
    print(f"Machine: {m['cpus']} cores, {m['machine']}, Python {m['python']}, {m['blas_threads']} BLAS thread. "
          f"Load average (1/5/15 min) before the run {fmt_load(data['load_average_before'])}, "
          f"after {fmt_load(data['load_average_after'])}.\n")
    print("| benchmark | machine baseline before / after (s) | load 1 min before / after |")
    print("|---|---|---|")
    for name, r in b.items():
        print(f"| {name} | {r['machine_baseline_before'].get('baseline_s')} / {r['machine_baseline_after'].get('baseline_s')} "
              f"| {r['load_average_before']['1min']} / {r['load_average_after']['1min']} |")
    print()
    if "solver_modal" in b:
        print("| modal case | dofs | modes | solve (s) | build + solve (s) | goal | met | norm. | single-shift eigsh (s) | speed-up | "
              "speed-up incl. Sturm count | max rel. freq. diff |")
        print("|---|---|---|---|---|---|---|---|---|---|---|---|")
        for name, r in b["solver_modal"]["cases"].items():
            p = r.get("single_shift_eigsh", {})
            print(f"| {name} | {r.get('dof_count')} | {r.get('mode_count')} | {r.get('modal_s')} | {r.get('total_s')} | {r.get('goal_s', '-')} | "
                  f"{r.get('meets_goal', '-')} | {r.get('normalised_total')} | {p.get('modal_s', '-')} | "
                  f"{r.get('speedup_vs_single_shift', '-')} | {r.get('speedup_vs_single_shift_with_sturm_count', '-')} | "
                  f"{fmt_e(p.get('max_relative_frequency_difference'))} |")
        print()
    if "solver_hammer" in b:
        h = b["solver_hammer"]
        print("| hammer example | study (s) | goal | met | norm. | peak RSS (MiB) |")
        print("|---|---|---|---|---|---|")
        for name, r in h["examples"].items():
            print(f"| {name} | {r.get('study_wall_time_s')} | {r.get('goal_s', '-')} | {r.get('meets_goal', '-')} | "
                  f"{r.get('normalised_study_time')} | {r.get('peak_rss_mib')} |")
        f = h["frf_path_vs_direct"]
        print()
        print("| FRF path vs direct solve (rig, x, 10 kHz) | value |")
        print("|---|---|")
        print(f"| dofs / kept modes / outputs / lines | {f['dof_count']} / {f['mode_count']} / {f['outputs']} / {f['frequency_lines']} |")
        print(f"| modal path total (s) | {f['modal_path']['total_s']} |")
        print(f"| modal path per line, one-off cost included (ms) | {1e3 * f['modal_path']['per_line_s']:.3f} |")
        print(f"| direct per line, from {f['direct_lines_solved']} lines (ms) | {1e3 * f['direct']['per_line_s']:.3f} |")
        print(f"| direct extrapolated to all lines (s) | {f['direct']['extrapolated_all_lines_s']} |")
        print(f"| ratio direct / modal per line | {f['ratio_direct_to_modal_per_line']} |")
        print(f"| ratio direct / modal, receptance evaluation only | {f['ratio_direct_to_modal_marginal_per_line']} |")
        print(f"| max / median of abs. difference over row peak | {fmt_e(f['agreement_max_error_over_row_peak'])} / "
              f"{fmt_e(f['agreement_median_error_over_row_peak'])} |")
        print()
    if "vehicle_track" in b:
        v = b["vehicle_track"]
        print("| vehicle-track example | study (s) | goal (s) | met | norm. | simulated m/s | m per baseline-time | peak RSS (MiB) |")
        print("|---|---|---|---|---|---|---|---|")
        for name, r in v["examples"].items():
            print(f"| {name} | {r.get('study_wall_time_s')} | {r.get('goal_s')} | {r.get('meets_goal')} | "
                  f"{r.get('normalised_study_time')} | {r.get('simulated_m_per_s')} | "
                  f"{r.get('simulated_m_per_baseline_time')} | {r.get('peak_rss_mib')} |")
        k = v["fastsim_numba_vs_numpy"]
        print()
        print(f"| FASTSIM case ({k['grid_nx']} x {k['grid_ny']} grid) | Fx (N) | numba (us/call) | NumPy (us/call) | speed-up | max rel. diff |")
        print("|---|---|---|---|---|---|")
        for name, r in k["cases"].items():
            print(f"| {name} | {r['fx_n']:.1f} | {1e6 * r['numba_per_call_s']:.2f} | {1e6 * r['numpy_per_call_s']:.1f} | "
                  f"{r['speedup']} | {fmt_e(r['max_relative_difference_fx_fy_power'])} |")
        print()
    if "api" in b:
        a = b["api"]
        print("| API figure | " + " | ".join(a[k]["backend"] for k in ("embedded", "team") if k in a) + " |")
        print("|---|" + "---|" * sum(k in a for k in ("embedded", "team")))
        keys = [k for k in ("embedded", "team") if k in a]
        print("| GET /api/health p50 (ms) | " + " | ".join(str(a[k]["health"]["p50_ms"]) for k in keys) + " |")
        for item in ("list_runs_page_of_50", "list_1000_runs_in_2_pages_of_500", "get_frf_json", "get_frf_npy"):
            print(f"| {item} p50 (ms) / ratio to health | " + " | ".join(
                f"{a[k][item]['p50_ms']} / {a[k]['latency_ratio_to_health_p50'][item]}" for k in keys) + " |")
        print("| queue: jobs per minute (1 worker) | " + " | ".join(str(a[k]["queue"]["jobs_per_minute"]) for k in keys) + " |")
        print(f"| in-process, back to back: jobs per minute | " + " | ".join(
            str(a["in_process"].get("jobs_per_minute")) for k in keys) + " |")
        print("| queue overhead ratio (queue time / in-process time) | " + " | ".join(
            str(a[k]["queue"]["queue_overhead_ratio"]) for k in keys) + " |")
    return 0


def fmt_load(load: dict) -> str:
    return f"{load['1min']} / {load['5min']} / {load['15min']}"


def fmt_e(x) -> str:
    return "-" if x is None else f"{x:.1e}"


if __name__ == "__main__":
    sys.exit(main())
