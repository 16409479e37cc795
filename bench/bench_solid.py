"""Benchmark of solid fidelity (CMS-reduced hex8 rail) against beam fidelity in the same run.

Goals (issue 9, 2 cores): solid track reduction cold <= 3 min and cached
<= 5 s; a solid vehicle-track run of 1.2 m cold <= 5 min and cached <= 60 s;
solid rig hammer test to 10 kHz <= 2 min; peak RSS <= 4 GiB.

Cases, each in its own Python process (its own peak RSS), with an empty
disk cache for "cold" and the cache just written for "cached":

* ``track-modal``: the paper-track (34 spans, type-II) modal study to 2 kHz,
  solid (cold, cached) and beam;
* ``rig-hammer``: the paper-rig type-3 x hammer test to 10 kHz, solid (cold,
  cached) and beam;
* ``vehicle-track``: 1.2 m of the paper-track (type-II) at 140 km/h with the
  defaults otherwise (paper start, non-steady contact, modes to 6 kHz),
  solid (cold: reduction, modes, indentation measure and tables; cached: the
  reduced track from disk, then the transient) and beam.

Beam runs are cold too (an empty cache of their own).

Ratios: solid / beam wall time (same run), and every time normalised by the
machine baseline of bench/_common.py. Writes ``bench/results/solid.json``.
Usage: ``python bench/bench_solid.py`` (or ``./dev bench solid``).
"""

from __future__ import annotations

import json
import shutil
import tempfile

from _common import Report, ratio, run_child

CHILD = r"""
import json, os, resource, sys, time
t0 = time.perf_counter()
from railcorr.schema import parse_study
from railcorr.studies import run_study
spec = json.loads(sys.argv[1])
phases = {}
last = [time.perf_counter(), "start"]
def progress(fraction, phase):
    now = time.perf_counter()
    phases[last[1]] = phases.get(last[1], 0.0) + now - last[0]
    last[0], last[1] = now, phase.split(":")[0]
result = run_study(parse_study(spec), progress=progress)
t1 = time.perf_counter()
s = result.summary
print(json.dumps({
    "wall_s": round(t1 - t0, 3),
    "study_s": s["wall_time_s"],
    "phases_s": {k: round(v, 3) for k, v in phases.items()},
    "mode_count": s.get("mode_count", s.get("modes_kept")),
    "reduced_dof_count": ((s.get("model") or {}).get("solid") or {}).get("reduced_dof_count"),
    "full_dof_equivalent": ((s.get("model") or {}).get("solid") or {}).get("full_dof_equivalent"),
    "dof_count": (s.get("model") or {}).get("dof_count"),
    "peak_rss_mib": round(resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0, 1),
}))
"""

CASES = {
    "track-modal": ({"kind": "modal", "model": {"preset": "paper-track", "longitudinal": "type-II"}, "fmax_hz": 2000.0},
                    180.0, 5.0),
    "rig-hammer": ({"kind": "hammer", "model": {"preset": "paper-rig", "constraint": 3}, "direction": "x",
                    "fmax_hz": 10000.0}, 120.0, None),
    "vehicle-track": ({"kind": "vehicle_track", "model": {"preset": "paper-track", "longitudinal": "type-II"},
                       "run_length_m": 1.2, "speed_kmh": 140.0}, 300.0, 60.0),
}
RSS_GOAL_MIB = 4096.0


def main() -> int:
    report = Report("solid", "solid track reduction cold <= 180 s, cached <= 5 s; rig hammer to 10 kHz <= 120 s; "
                             "vehicle-track 1.2 m cold <= 300 s, cached <= 60 s; RSS <= 4 GiB")
    report.data["cases"] = {}
    ok = True
    for name, (study, cold_goal, cached_goal) in CASES.items():
        cache = tempfile.mkdtemp(prefix="railcorr-bench-solid-")
        try:
            rows = {}
            beam = dict(study, model=dict(study["model"], fidelity="beam"))
            solid = dict(study, model=dict(study["model"], fidelity="solid"))
            # beam cold too (its own empty cache), so that the ratios compare like with like
            beam_env = f"import os; os.environ['RAILCORR_CACHE_DIR'] = {cache + '-beam'!r}\n"
            rows["beam"] = run_child(beam_env + CHILD, json.dumps(beam), timeout_s=1800)
            env_code = f"import os; os.environ['RAILCORR_CACHE_DIR'] = {cache!r}\n"
            rows["solid_cold"] = run_child(env_code + CHILD, json.dumps(solid), timeout_s=1800)
            rows["solid_cached"] = run_child(env_code + CHILD, json.dumps(solid), timeout_s=1800)
        finally:
            shutil.rmtree(cache, ignore_errors=True)
            shutil.rmtree(cache + "-beam", ignore_errors=True)
        row = dict(rows, study=study)
        if any("error" in r for r in rows.values()):
            ok = False
            report.data["cases"][name] = row
            continue
        for key in ("beam", "solid_cold", "solid_cached"):
            rows[key]["normalised_wall"] = report.normalised(rows[key]["wall_s"])
        row["solid_cold_over_beam"] = ratio(rows["solid_cold"]["wall_s"], rows["beam"]["wall_s"], 2)
        row["solid_cached_over_beam"] = ratio(rows["solid_cached"]["wall_s"], rows["beam"]["wall_s"], 2)
        row["goal_cold_s"] = cold_goal
        row["meets_cold_goal"] = rows["solid_cold"]["wall_s"] <= cold_goal
        ok &= row["meets_cold_goal"]
        if cached_goal is not None:
            row["goal_cached_s"] = cached_goal
            row["meets_cached_goal"] = rows["solid_cached"]["wall_s"] <= cached_goal
            ok &= row["meets_cached_goal"]
        row["meets_rss_goal"] = max(r["peak_rss_mib"] for r in rows.values()) <= RSS_GOAL_MIB
        ok &= row["meets_rss_goal"]
        report.data["cases"][name] = row
        print(f"{name}: beam {rows['beam']['wall_s']} s, solid cold {rows['solid_cold']['wall_s']} s, "
              f"cached {rows['solid_cached']['wall_s']} s, peak RSS {rows['solid_cold']['peak_rss_mib']} MiB", flush=True)
    report.data["goal_met"] = ok
    report.write()
    return 0 if ok else 1


if __name__ == "__main__":
    raise SystemExit(main())
