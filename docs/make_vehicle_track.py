"""Figures and numbers of docs/vehicle-track.md (docs/img/vt_*.png, docs/img/vt_numbers.json).

Run from the repository root: ``.venv/bin/python docs/make_vehicle_track.py [PART ...]``
(about five minutes on two cores; PART: convergence, forces_and_wear, comparison,
seat_harmonics, default all; the numbers of the parts not run are kept). Everything comes from the solver as a user
would run it; nothing here is tuned.
"""

from __future__ import annotations

import json
import time
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from railcorr.contact.hertz import wheel_rail_hertz  # noqa: E402
from railcorr.models import build_model  # noqa: E402
from railcorr.models.vehicle import vehicle_parameters  # noqa: E402
from railcorr.post.corrugation import bandpass, resample_uniform  # noqa: E402
from railcorr.schema import parse_study  # noqa: E402
from railcorr.solvers.modal import modal_analysis  # noqa: E402
from railcorr.solvers.transient import ContactParameters, simulate  # noqa: E402
from railcorr.studies import run_study  # noqa: E402
from railcorr.studies.vehicle_track import SAMPLE_M, _reduce  # noqa: E402

IMG = Path(__file__).parent / "img"
IMG.mkdir(exist_ok=True)
numbers: dict = {}


def forces_and_wear() -> None:
    study = parse_study(json.loads(Path("examples/vehicle-track-degraded.json").read_text()))
    t0 = time.perf_counter()
    res = run_study(study)
    numbers["vehicle_track"] = {k: res.summary[k] for k in ("longitudinal_force", "normal_force", "wear", "mode_matches")}
    numbers["vehicle_track"]["wall_time_s"] = time.perf_counter() - t0
    f = res.item("contact_forces").arrays
    w = res.item("wear").arrays
    fig, ax = plt.subplots(3, 1, figsize=(9, 8), sharex=True)
    ax[0].plot(f["x_m"], f["normal_force_n"] / 1e3, lw=0.8)
    ax[0].set_ylabel("normal force, kN")
    ax[1].plot(f["x_m"], f["longitudinal_force_bandpassed_n"], lw=0.8, label="longitudinal force, 20-80 mm band")
    ax[1].set_ylabel("Fx band-passed, N")
    ax[2].plot(w["x_m"], w["differential_wear_bandpassed_m"] * 1e9, lw=0.8, color="C3")
    ax[2].set_ylabel("diff. wear band-passed, nm")
    ax[2].set_xlabel("distance from position O, m")
    ax[0].set_title("Degraded fastening, 140 km/h, mu = 0.4, traction 0.15 (one passage)")
    fig.tight_layout()
    fig.savefig(IMG / "vt_forces_wear.png", dpi=110)
    plt.close(fig)

    s = res.item("spectrum")
    lam = s.arrays["wavelength_m"] * 1e3
    band = (lam >= 15) & (lam <= 100)
    fig, ax = plt.subplots(2, 1, figsize=(9, 6), sharex=True)
    ax[0].semilogy(lam[band], s.arrays["longitudinal_force_psd_n2_m"][band], label="longitudinal force")
    ax[0].semilogy(lam[band], s.arrays["normal_force_psd_n2_m"][band], label="normal force", alpha=0.7)
    ax[0].set_ylabel("PSD, N^2 m")
    ax[1].semilogy(lam[band], s.arrays["differential_wear_psd_m2_m"][band], color="C3")
    ax[1].set_ylabel("PSD, m^2 m")
    ax[1].set_xlabel("wavelength, mm")
    v = study.speed_m_per_s
    for fm in s.meta["longitudinal_modes_hz"]:
        lm = v / fm * 1e3
        if 15 <= lm <= 100:
            for a in ax:
                a.axvline(lm, color="k", lw=0.5, ls=":")
    for p in s.meta["peaks"]["longitudinal_force"]:
        ax[0].plot(p["wavelength_mm"], p["psd"], "kv")
    ax[0].legend()
    ax[0].set_title("Band-passed spectra; dotted: longitudinal modes at lambda = v / f; triangles: peaks")
    fig.tight_layout()
    fig.savefig(IMG / "vt_spectra.png", dpi=110)
    plt.close(fig)


def comparison() -> None:
    study = parse_study(json.loads(Path("examples/constraint-comparison.json").read_text()))
    t0 = time.perf_counter()
    res = run_study(study)
    rows = res.item("comparison").meta["rows"]
    numbers["comparison"] = {"rows": rows, "wall_time_s": time.perf_counter() - t0}
    fig, ax = plt.subplots(1, 3, figsize=(11, 3.6))
    names = [r["constraint"] for r in rows]
    ax[0].bar(names, [r["longitudinal_force_fluctuation_rms_n"] for r in rows])
    ax[0].set_title("longitudinal force, RMS band-passed (N)")
    ax[1].bar(names, [r["normal_force_fluctuation_rms_n"] for r in rows], color="C1")
    ax[1].set_title("normal force, RMS band-passed (N)")
    ax[2].bar(names, [1e9 * r["differential_wear_fluctuation_rms_m"] for r in rows], color="C3")
    ax[2].set_title("differential wear, RMS band-passed (nm)")
    fig.tight_layout()
    fig.savefig(IMG / "vt_comparison.png", dpi=110)
    plt.close(fig)
    fig, ax = plt.subplots(len(names), 1, figsize=(9, 2.2 * len(names)), sharex=True, sharey=True)
    for a, name in zip(np.atleast_1d(ax), names):
        f = res.item(f"contact_forces_{name}").arrays
        a.plot(f["x_m"], f["longitudinal_force_bandpassed_n"], lw=0.7)
        a.set_ylabel(f"{name}\nFx bp, N")
    np.atleast_1d(ax)[-1].set_xlabel("distance from position O, m")
    fig.tight_layout()
    fig.savefig(IMG / "vt_comparison_signals.png", dpi=110)
    plt.close(fig)


def convergence() -> None:
    study = parse_study({"kind": "vehicle_track", "run_length_m": 0.5})
    model = build_model(study.model)
    fmax_all = 7000.0
    modal = modal_analysis(model, fmax_all)
    x0 = model.origin_x_m
    veh = vehicle_parameters(study.vehicle, study.traction_coefficient)
    e, nu = study.model.young_modulus_pa, study.model.poisson_ratio
    hertz = wheel_rail_hertz(0.46, 0.3, e, nu)
    contact = ContactParameters(hertz, 0.4, e / (2 * (1 + nu)), nu)
    a0 = hertz.semi_axes_m(veh.static_wheel_load_n)[0]
    full = _reduce(model, modal, x0 - 0.05, x0 + 0.55, fmax_all, a0)
    no_residual = _reduce(model, modal, x0 - 0.05, x0 + 0.55, fmax_all, a0)
    no_residual.static_z = None
    no_residual.static_x = None
    point = _reduce(model, modal, x0 - 0.05, x0 + 0.55, fmax_all, None)
    point.static_z = None
    point.static_x = None
    tracks = {"default": full, "no residual": no_residual, "point, no residual": point}
    v = study.speed_m_per_s

    def measure(tr, dt):
        r = simulate(tr, veh, contact, v, x0, 0.5, dt, start=study.start, tangential_contact=study.tangential_contact)
        xr = r["x_m"] - x0
        out = {}
        for key in ("normal_force_n", "longitudinal_force_n"):
            xs, sig = resample_uniform(xr, r[key], SAMPLE_M, 0.0, 0.48)
            out[key] = float(np.sqrt(np.mean(bandpass(sig, SAMPLE_M)[xs >= study.settle_distance_m] ** 2)))
        return out, tr.mode_count

    modes = {}
    for variant, track in tracks.items():
        modes[variant] = []
        for fm in (1500.0, 2000.0, 3000.0, 4000.0, 5000.0, 6000.0, 7000.0):
            vals, count = measure(track.truncated(fm), 1e-6)
            modes[variant].append({"mode_fmax_hz": fm, "modes": count, **vals})
    steps = []
    for dt in (8e-6, 4e-6, 2e-6, 1e-6, 0.5e-6):
        vals, _ = measure(tracks["default"].truncated(6000.0), dt)
        steps.append({"time_step_s": dt, **vals})
    numbers["convergence"] = {"modes": modes, "time_step": steps, "patch_half_length_m": a0}
    fig, ax = plt.subplots(1, 2, figsize=(11, 3.8))
    for key, lab, col in (("longitudinal_force_n", "longitudinal", "C0"), ("normal_force_n", "normal", "C1")):
        for variant, style in (("default", "o-"), ("no residual", "s--"), ("point, no residual", "x:")):
            rows = modes[variant]
            ref = modes["default"][-1][key]
            ax[0].plot([m["mode_fmax_hz"] for m in rows], [m[key] / ref for m in rows], style, color=col,
                       label=f"{lab}, {variant}")
        ref = steps[-1][key]
        ax[1].semilogx([s["time_step_s"] for s in steps], [s[key] / ref for s in steps], "o-", color=col, label=lab)
    ax[0].axvline(6000.0, color="k", ls=":", lw=0.8)
    ax[0].set_xlabel("modes kept up to, Hz (dt = 1 us)")
    ax[0].set_ylabel("band-passed force RMS / default at 7 kHz")
    ax[1].axvline(2e-6, color="k", ls=":", lw=0.8)
    ax[1].set_xlabel("time step, s (modes to 6 kHz, default contact)")
    ax[1].set_ylabel("band-passed force RMS / finest step")
    for a in ax:
        a.legend(fontsize=7)
        a.grid(alpha=0.3)
    fig.suptitle("Convergence of the force fluctuation (degraded track, 0.5 m run, default start and contact); "
                 "dotted: defaults", fontsize=9)
    fig.tight_layout()
    fig.savefig(IMG / "vt_convergence.png", dpi=110)
    plt.close(fig)


def seat_harmonics() -> None:
    """Sleeper harmonics (orders 7-17) of the static railhead receptance along the rail, per seat model.

    The vertical deflection under a unit vertical railhead load, both at x,
    for x over four spans of the fine zone every 5 mm (span_count 20,
    type-I), Hann window over the record (railcorr.post.receptance, which
    tests/vehicle/test_vt_seat.py checks).
    """
    from railcorr.post.receptance import sleeper_harmonics
    from railcorr.schema import TrackModel

    orders = np.arange(7, 18)
    out = {}
    for seat in ("points", "distributed"):
        h = sleeper_harmonics(build_model(TrackModel(span_count=20, seat=seat, longitudinal="type-I")))
        out[seat] = {"orders": h.orders.tolist(), "amplitude_m_per_n": h.amplitude_m_per_n.tolist(),
                     "mean_m_per_n": h.mean_m_per_n, "x_m": h.x_m.tolist(), "receptance_m_per_n": h.receptance_m_per_n.tolist()}
    numbers["seat_harmonics"] = {k: {kk: v[kk] for kk in ("orders", "amplitude_m_per_n", "mean_m_per_n")}
                                 for k, v in out.items()}
    fig, ax = plt.subplots(1, 2, figsize=(11, 3.8))
    for k, (seat, v) in enumerate(out.items()):
        ax[0].plot(np.array(v["x_m"]), np.array(v["receptance_m_per_n"]) * 1e9, label=seat, lw=0.9)
        ax[1].bar(orders + (k - 0.5) * 0.4, np.array(v["amplitude_m_per_n"]) * 1e12, 0.4, label=seat)
    ax[0].set_xlabel("load position from a sleeper, m")
    ax[0].set_ylabel("static head receptance, mm/MN")
    ax[0].legend()
    ax[1].set_xlabel("sleeper-passing order (period 0.6 m)")
    ax[1].set_ylabel("harmonic amplitude, um/MN")
    ax[1].set_xticks(orders)
    ax[1].legend()
    ax[1].set_title("orders 7-17 (the 20-80 mm band at 140 km/h)", fontsize=9)
    fig.tight_layout()
    fig.savefig(IMG / "vt_seat_harmonics.png", dpi=110)
    plt.close(fig)


if __name__ == "__main__":
    import sys

    only = sys.argv[1:] or ["convergence", "forces_and_wear", "comparison", "seat_harmonics"]
    path = IMG / "vt_numbers.json"
    if path.exists():
        numbers.update(json.loads(path.read_text()))
    for name in only:
        globals()[name]()
    path.write_text(json.dumps(numbers, indent=2, default=float))
    print(json.dumps({k: numbers[k] for k in only if k in numbers and k != "seat_harmonics"}, indent=1, default=float)[:4000])
