"""Sensitivity of the constraint ranking to the modelling choices (docs/vehicle-track.md, section 8).

Run from the repository root (about 20 minutes on two cores, niced)::

    nice -n 10 .venv/bin/python docs/sensitivity_vehicle_track.py          # everything
    nice -n 10 .venv/bin/python docs/sensitivity_vehicle_track.py --long   # only the default-window part
    .venv/bin/python docs/sensitivity_vehicle_track.py --table             # tables from the JSON

It runs the vehicle-track study of ``examples/constraint-comparison.json``
(paper-track, 140 km/h, traction 0.15, mu 0.4) for types I, II and III:

* every combination of ``start`` (paper, moving) x ``tangential_contact``
  (fastsim-transient, fastsim-steady) x ``seat`` (distributed, points), in
  the default window (2.4 m run analysed from 0.6 m) and in the earlier one
  (1.2 m from 0.1 m);
* with the defaults, the start moved 0.3 m before and after position O, in
  both windows;
* with the defaults, a 2.4 m run analysed from 0.4 m (against 1.2 m from
  the default settle distance), and windows of that long run starting at
  0.05-0.6 m (the settle table);
* with the defaults, each type at time steps of 8, 4, 2, 1 and 0.5 us (the
  time-step table).

For each run: the 20-80 mm band-passed Fx RMS, the mean Fx over the window,
the three largest Fx peaks and the nearest longitudinal compression mode of
the same track (railcorr's own mode matching). Results go to
docs/img/vt_sensitivity.json; ``--table`` prints the markdown tables of the
docs from that file. Nothing is tuned.
"""

from __future__ import annotations

import json
import sys
import time
from pathlib import Path

import numpy as np

from railcorr.post.corrugation import bandpass, resample_uniform
from railcorr.schema import parse_study
from railcorr.studies.vehicle_track import END_MARGIN_M, SAMPLE_M, simulate_track

OUT = Path(__file__).parent / "img" / "vt_sensitivity.json"
CONSTRAINTS = ("type-I", "type-II", "type-III")
BASE = {"start": "paper", "contact": "fastsim-transient", "seat": "distributed"}


def _study(constraint: str, start: str, contact: str, seat: str, run_m: float = 1.2, settle_m: float | None = None,
           dt_s: float | None = None):
    data = {"kind": "vehicle_track", "model": {"preset": "paper-track", "longitudinal": constraint, "seat": seat},
            "speed_kmh": 140, "traction_coefficient": 0.15, "friction_coefficient": 0.4,
            "start": start, "tangential_contact": contact, "run_length_m": run_m}
    if settle_m is not None:
        data["settle_m"] = settle_m
    if dt_s is not None:
        data["time_step_s"] = dt_s
    return parse_study(data)


def window_figures(parts, lo_m: float, hi_m: float) -> dict:
    """Fx RMS (band-passed over the record from the start, then cut) and mean Fx over [lo, hi] m."""
    res = parts.transient
    x_rel = res["x_m"] - res["x_m"][0]
    xs, fx = resample_uniform(x_rel, res["longitudinal_force_n"], SAMPLE_M, 0.0, hi_m)
    bp = bandpass(fx, SAMPLE_M)
    win = xs >= lo_m - 1e-12
    return {"fx_rms_n": float(np.sqrt(np.mean(bp[win] ** 2))), "fx_mean_n": float(np.mean(fx[win]))}


def one(constraint, start, contact, seat, offset_m=0.0, run_m=1.2, settle_m=0.1, dt_s=None) -> tuple[dict, object]:
    study = _study(constraint, start, contact, seat, run_m, settle_m, dt_s)
    t0 = time.perf_counter()
    parts = simulate_track(study, study.model, lambda f, p: None, lambda: False, start_offset_m=offset_m)
    b = parts.blocks
    row = {
        "constraint": constraint, "start": start, "tangential_contact": contact, "seat": seat,
        "start_offset_m": offset_m, "run_length_m": run_m, "settle_m": study.settle_distance_m,
        "time_step_s": float(study.time_step_s),
        "fx_rms_n": b["longitudinal_force"]["fluctuation_rms_n"],
        "fx_mean_n": b["longitudinal_force"]["mean_n"],
        "normal_rms_n": b["normal_force"]["fluctuation_rms_n"],
        "wear_rms_m": b["wear"]["fluctuation_rms_m"],
        "force_share": b["diagnosis"]["longitudinal_force_fluctuation_by_source"]["share"],
        "peaks": [{"frequency_hz": p["frequency_hz"], "wavelength_mm": p["wavelength_mm"],
                   "sleeper_passing_order": p["sleeper_passing_order"]}
                  for p in b["longitudinal_force"]["peaks"][:3]],
        "matches": [{k: m.get(k) for k in ("peak_frequency_hz", "mode_frequency_hz", "difference_percent", "within_resolution")}
                    for m in parts.matches[:3]],
        "longitudinal_modes_in_band_hz": [float(f) for f in parts.longitudinal_modes_hz if 400 <= f <= 2100],
        "wall_s": round(time.perf_counter() - t0, 2),
    }
    print(json.dumps({k: row[k] for k in ("constraint", "start", "tangential_contact", "seat", "start_offset_m",
                                          "run_length_m", "time_step_s", "fx_rms_n", "wall_s")}), flush=True)
    return row, parts


def ranking(rows: list[dict]) -> list[str]:
    return [r["constraint"] for r in sorted(rows, key=lambda r: r["fx_rms_n"])]


def long_window() -> dict:
    """The factorial and the start offsets again in the default window (2.4 m run, settle 0.6 m)."""
    out: dict = {"factorial_long": [], "offset_long": []}
    for start in ("paper", "moving"):
        for contact in ("fastsim-transient", "fastsim-steady"):
            for seat in ("distributed", "points"):
                rows = [one(c, start, contact, seat, run_m=2.4, settle_m=0.6)[0] for c in CONSTRAINTS]
                out["factorial_long"].append({"start": start, "tangential_contact": contact, "seat": seat,
                                              "ranking": ranking(rows), "rows": rows})
    for offset in (-0.3, 0.3):
        rows = [one(c, **BASE, offset_m=offset, run_m=2.4, settle_m=0.6)[0] for c in CONSTRAINTS]
        out["offset_long"].append({"start_offset_m": offset, "ranking": ranking(rows), "rows": rows})
    data = json.loads(OUT.read_text()) if OUT.exists() else {}
    data.update(out)
    OUT.write_text(json.dumps(data, indent=1) + "\n")
    print(f"wrote {OUT}")
    return data


def main() -> dict:
    out: dict = {"factorial": [], "offset": [], "run_length": [], "settle": [], "time_step": []}
    for start in ("paper", "moving"):
        for contact in ("fastsim-transient", "fastsim-steady"):
            for seat in ("distributed", "points"):
                rows = [one(c, start, contact, seat)[0] for c in CONSTRAINTS]
                out["factorial"].append({"start": start, "tangential_contact": contact, "seat": seat,
                                         "ranking": ranking(rows), "rows": rows})
    for offset in (-0.3, 0.3):
        rows = [one(c, **BASE, offset_m=offset)[0] for c in CONSTRAINTS]
        out["offset"].append({"start_offset_m": offset, "ranking": ranking(rows), "rows": rows})
    long_rows = []
    for c in CONSTRAINTS:
        row, parts = one(c, **BASE, run_m=2.4, settle_m=0.4)
        long_rows.append(row)
        for lo in (0.05, 0.1, 0.2, 0.3, 0.4, 0.6):
            for hi in (1.2 - END_MARGIN_M, 2.4 - END_MARGIN_M):
                out["settle"].append({"constraint": c, "window_m": [lo, hi], **window_figures(parts, lo, hi)})
    out["run_length"].append({"run_length_m": 2.4, "settle_m": 0.4, "ranking": ranking(long_rows), "rows": long_rows})
    for c in CONSTRAINTS:
        for dt in (8e-6, 4e-6, 2e-6, 1e-6, 5e-7):
            out["time_step"].append(one(c, **BASE, dt_s=dt)[0])
    OUT.parent.mkdir(exist_ok=True)
    OUT.write_text(json.dumps(out, indent=1) + "\n")
    print(f"wrote {OUT}")
    return out


def _fmt_peaks(row: dict) -> str:
    parts = []
    for m in row["matches"]:
        if m.get("mode_frequency_hz") is None:
            parts.append(f"{m['peak_frequency_hz']:.0f}")
        else:
            parts.append(f"{m['peak_frequency_hz']:.0f} ({m['mode_frequency_hz']:.0f})")
    return ", ".join(parts)


def table(data: dict) -> str:
    lines = []
    if "factorial_long" in data:
        lines += ["Default window (2.4 m run, analysed from 0.6 m):", ""]
        lines += _factorial(data["factorial_long"])
        lines += ["", "| defaults, variant | Fx RMS I / II / III, N | ranking (best first) |", "|---|---|---|"]
        for g in data["offset_long"]:
            by = {r["constraint"]: r for r in g["rows"]}
            lines.append(f"| start {g['start_offset_m']:+.1f} m from O | "
                         + " / ".join(f"{by[c]['fx_rms_n']:.1f}" for c in CONSTRAINTS) + f" | {' < '.join(g['ranking'])} |")
        lines += ["", "Earlier window (1.2 m run, analysed from 0.1 m):", ""]
    lines += _factorial(data["factorial"])
    return "\n".join(lines + [_rest(data)])


def _factorial(groups: list) -> list:
    lines = ["| start | contact | seat | Fx RMS I / II / III, N | ranking (best first) | Fx peaks, Hz (nearest longitudinal mode), type I / type III |",
             "|---|---|---|---|---|---|"]
    for g in groups:
        by = {r["constraint"]: r for r in g["rows"]}
        rms = " / ".join(f"{by[c]['fx_rms_n']:.1f}" for c in CONSTRAINTS)
        lines.append(f"| {g['start']} | {g['tangential_contact']} | {g['seat']} | {rms} | {' < '.join(g['ranking'])} | "
                     f"{_fmt_peaks(by['type-I'])} / {_fmt_peaks(by['type-III'])} |")
    return lines


def _rest(data: dict) -> str:
    lines = ["", "| 1.2 m run from 0.1 m, variant | Fx RMS I / II / III, N | ranking (best first) |", "|---|---|---|"]
    for g in data["offset"]:
        by = {r["constraint"]: r for r in g["rows"]}
        lines.append(f"| start {g['start_offset_m']:+.1f} m from O | "
                     + " / ".join(f"{by[c]['fx_rms_n']:.1f}" for c in CONSTRAINTS) + f" | {' < '.join(g['ranking'])} |")
    for g in data["run_length"]:
        by = {r["constraint"]: r for r in g["rows"]}
        lines.append(f"| {g['run_length_m']} m run, settle {g['settle_m']} m | "
                     + " / ".join(f"{by[c]['fx_rms_n']:.1f}" for c in CONSTRAINTS) + f" | {' < '.join(g['ranking'])} |")
    lines += ["", "| window, m | Fx RMS I / II / III, N | mean Fx I / II / III, N |", "|---|---|---|"]
    wins = sorted({tuple(s["window_m"]) for s in data["settle"]}, key=lambda w: (w[1], w[0]))
    for w in wins:
        rows = {s["constraint"]: s for s in data["settle"] if tuple(s["window_m"]) == w}
        lines.append(f"| {w[0]:.2f}-{w[1]:.2f} | " + " / ".join(f"{rows[c]['fx_rms_n']:.1f}" for c in CONSTRAINTS)
                     + " | " + " / ".join(f"{rows[c]['fx_mean_n']:.0f}" for c in CONSTRAINTS) + " |")
    lines += ["", "| time step, us | Fx RMS I / II / III, N | change against 0.5 us, I / II / III |", "|---|---|---|"]
    steps = sorted({r["time_step_s"] for r in data["time_step"]}, reverse=True)
    by = {(r["constraint"], r["time_step_s"]): r["fx_rms_n"] for r in data["time_step"]}
    ref = {c: by[(c, min(steps))] for c in CONSTRAINTS}
    for dt in steps:
        lines.append(f"| {dt * 1e6:g} | " + " / ".join(f"{by[(c, dt)]:.3f}" for c in CONSTRAINTS) + " | "
                     + " / ".join(f"{100 * (by[(c, dt)] / ref[c] - 1):+.3f} %" for c in CONSTRAINTS) + " |")
    return "\n".join(lines)


if __name__ == "__main__":
    if "--table" in sys.argv:
        print(table(json.loads(OUT.read_text())))
    elif "--long" in sys.argv:
        print(table(long_window()))
    else:
        main()
        print(table(long_window()))
