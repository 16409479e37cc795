"""Draw the figures of docs/validation-frf.md (docs/img/frf_*.png) and print their numbers.

Run from the repository root: ``.venv/bin/python docs/make_validation_frf.py``
(about a minute on 2 cores). Everything is computed from the solver; nothing
is tuned toward the paper's figures.
"""

from __future__ import annotations

import json
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
import scipy.sparse as sp  # noqa: E402
import scipy.sparse.linalg as spla  # noqa: E402

from railcorr.models import build_model  # noqa: E402
from railcorr.post.frf import estimate_frf  # noqa: E402
from railcorr.schema import parse_study  # noqa: E402
from railcorr.solvers.harmonic import reduce_system  # noqa: E402
from railcorr.solvers.impact import simulate_impact  # noqa: E402
from railcorr.solvers.modal import modal_analysis  # noqa: E402
from railcorr.studies import run_study  # noqa: E402

IMG = Path(__file__).resolve().parent / "img"
ZETA = 0.005  # the hammer study's default modal damping ratio


def db(h):
    return 20 * np.log10(np.maximum(np.abs(h), 1e-300))


def direct_at(model, c_total, s_values, b_in, b_out):
    """(K + s C + s^2 M) u = b solved for every dof at complex s, with the same
    modal damping ratio added as a full-rank matrix over the given modes."""
    out = []
    for s in s_values:
        A = sp.csc_matrix(model.K + s * c_total + s * s * model.M, dtype=complex)
        out.append((b_out @ spla.splu(A).solve(b_in))[:, 0])
    return np.array(out).T


def rig_setup(constraint=3, fmax=10000.0, mode_factor=2.0):
    spec = parse_study({"kind": "hammer", "model": {"preset": "paper-rig", "constraint": constraint}, "direction": "x", "fmax_hz": fmax})
    model = build_model(spec.model)
    modal = modal_analysis(model, mode_factor * fmax)
    return spec, model, modal


def fig_impact_vs_modal_vs_direct(numbers):
    spec, model, modal = rig_setup()
    out_op = model.readout_operator("x")[[0, 4]]  # accelerometer 1 (driving point) and 5
    in_op = model.displacement_operator([model.positions_m[0]], "x")
    # The same damping in both: the model's dampers plus stiffness-proportional
    # damping beta K (zeta = 0.5 % at 5 kHz). As a matrix it enters the direct
    # solve unchanged and the reduction through Phi^T C Phi, so both describe
    # exactly the same system (a modal damping ratio would have no sparse
    # full-model form).
    beta = 2 * ZETA / (2 * np.pi * 5000.0)
    c_total = sp.csr_matrix(model.C + beta * model.K)
    red = reduce_system(modal.frequency_hz, modal.shapes, out_op, in_op, K=model.K, M=model.M, C=c_total)
    rec = simulate_impact(red)
    est = estimate_frf(rec.force_n, rec.acceleration_m_per_s2, rec.sample_rate_hz, fmax_hz=10000.0)
    f = est.frequency_hz
    h_win = red.windowed_receptance(f, est.decay_rate_1_per_s)[:, 0, :]
    fd = np.geomspace(50.0, 10000.0, 160)
    a = est.decay_rate_1_per_s
    sd = 2j * np.pi * fd + a
    hd = direct_at(model, c_total, sd, in_op.toarray().T, out_op) * (sd / (2j * np.pi * fd)) ** 2
    band = f >= 31.25
    dev_modal = np.abs(est.receptance_m_per_n - h_win)[:, band].max(axis=1) / np.abs(h_win[:, band]).max(axis=1)
    hm_at_d = red.windowed_receptance(fd, a)[:, 0, :]
    dev_direct = np.abs(hm_at_d - hd).max(axis=1) / np.abs(hd).max(axis=1)
    numbers["impact_vs_modal_max_dev_rel_peak"] = dev_modal.tolist()
    numbers["modal_vs_direct_max_dev_rel_peak"] = dev_direct.tolist()
    fig, axes = plt.subplots(2, 1, figsize=(9, 7), sharex=True)
    for i, (ax, label) in enumerate(zip(axes, ("accelerometer 1 (driving point)", "accelerometer 5"))):
        ax.semilogx(f, db(est.receptance_m_per_n[i]), lw=1.6, label="simulated impact, Eq. 2 (H1, 5 impacts)")
        ax.semilogx(f, db(h_win[i]), "--", lw=1.0, label="modal superposition + residual (same window)")
        ax.semilogx(fd, db(hd[i]), "k.", ms=3, label="direct sparse solve (K + sC + s²M)u = f")
        ax.set_ylabel("|receptance| (dB re 1 m/N)")
        ax.set_title(f"paper-rig, constraint 3, x impact at 1 → x response at {label}")
        ax.grid(True, which="both", alpha=0.3)
    axes[0].legend(fontsize=8)
    axes[1].set_xlabel("frequency (Hz)")
    fig.tight_layout()
    fig.savefig(IMG / "frf_impact_vs_modal_vs_direct.png", dpi=110)
    plt.close(fig)


def fig_truncation(numbers):
    spec, model, modal = rig_setup(mode_factor=3.0)
    out_op = model.readout_operator("x")[[0]]
    in_op = model.displacement_operator([model.positions_m[0]], "x")
    fd = np.geomspace(100.0, 10000.0, 200)
    # no modal damping here: the dampers only, so the direct solve is exact
    hd = direct_at(model, model.C, 2j * np.pi * fd, in_op.toarray().T, out_op)[0]
    factors = [1.0, 1.1, 1.25, 1.5, 2.0, 3.0]
    rows = []
    curves = {}
    for fac in factors:
        keep = modal.frequency_hz <= fac * 10000.0
        for res in (False, True):
            red = reduce_system(modal.frequency_hz[keep], modal.shapes[:, keep], out_op, in_op, K=model.K, M=model.M, C=model.C, residual=res)
            h = red.receptance_at(2j * np.pi * fd, residual=res)[0, 0]
            err = float(np.sqrt(np.mean(np.abs(h - hd) ** 2 / np.abs(hd) ** 2)))
            rows.append({"mode_fmax_factor": fac, "modes": int(keep.sum()), "residual": res, "rms_relative_error": err})
            if fac in (1.0, 2.0):
                curves[fac, res] = h
    numbers["truncation"] = rows
    fig, (ax1, ax2) = plt.subplots(1, 2, figsize=(12, 4.5))
    for res, style in ((False, "o-"), (True, "s-")):
        sel = [r for r in rows if r["residual"] == res]
        ax1.semilogy([r["modes"] for r in sel], [r["rms_relative_error"] for r in sel], style,
                     label="with residual term" if res else "truncated sum only")
    for r in rows:
        if r["residual"]:
            ax1.annotate(f"{r['mode_fmax_factor']:g}×fmax", (r["modes"], r["rms_relative_error"]), fontsize=7)
    ax1.set_xlabel("modes kept")
    ax1.set_ylabel("RMS relative error vs direct solve, 100 Hz–10 kHz")
    ax1.set_title("modal truncation, driving point x (rig, constraint 3)")
    ax1.grid(True, which="both", alpha=0.3)
    ax1.legend()
    ax2.semilogx(fd, db(hd), "k", lw=2, label="direct solve")
    ax2.semilogx(fd, db(curves[1.0, False]), lw=1, label="modes to 1×fmax, no residual")
    ax2.semilogx(fd, db(curves[1.0, True]), "--", lw=1, label="modes to 1×fmax + residual")
    ax2.semilogx(fd, db(curves[2.0, True]), ":", lw=1.5, label="modes to 2×fmax + residual")
    ax2.set_xlabel("frequency (Hz)")
    ax2.set_ylabel("|receptance| (dB re 1 m/N)")
    ax2.grid(True, which="both", alpha=0.3)
    ax2.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(IMG / "frf_truncation.png", dpi=110)
    plt.close(fig)


def fig_coherence(numbers):
    study = parse_study({"kind": "hammer", "model": {"preset": "paper-rig", "constraint": 3}, "direction": "x",
                         "fmax_hz": 10000, "noise_fraction": 0.05, "seed": 1})
    result = run_study(study)
    frf = result.item("frf")
    f = frf.arrays["frequency_hz"]
    rows = frf.meta["rows"]
    i1 = next(i for i, r in enumerate(rows) if r["position"] == 1 and r["direction"] == "x")
    i9 = next(i for i, r in enumerate(rows) if r["position"] == 9 and r["direction"] == "x")
    coh = frf.arrays["coherence"]
    numbers["coherence_noise_5pct"] = {"median_p1": float(np.median(coh[i1])), "min_p1": float(coh[i1].min()),
                                        "median_p9": float(np.median(coh[i9]))}
    fig, (ax1, ax2) = plt.subplots(2, 1, figsize=(9, 6), sharex=True)
    ax1.semilogx(f, db(frf.arrays["receptance_m_per_n"][i1]), label="accelerometer 1 x (driving point)")
    ax1.semilogx(f, db(frf.arrays["receptance_m_per_n"][i9]), label="accelerometer 9 x (far end)")
    ax1.semilogx(f, db(result.item("frf_modal").arrays["receptance_m_per_n"][i1]), "k--", lw=0.8, label="modal FRF at 1 (no window, no noise)")
    ax1.set_ylabel("|receptance| (dB re 1 m/N)")
    ax1.set_title("paper-rig type 3, x impacts, 5 % white noise on force and responses, 5 averages")
    ax1.legend(fontsize=8)
    ax1.grid(True, which="both", alpha=0.3)
    ax2.semilogx(f, coh[i1], label="accelerometer 1 x")
    ax2.semilogx(f, coh[i9], label="accelerometer 9 x")
    ax2.set_ylabel("coherence (-)")
    ax2.set_xlabel("frequency (Hz)")
    ax2.set_ylim(0, 1.05)
    ax2.legend(fontsize=8)
    ax2.grid(True, which="both", alpha=0.3)
    fig.tight_layout()
    fig.savefig(IMG / "frf_coherence.png", dpi=110)
    plt.close(fig)


def fig_ods_and_dispersion(numbers):
    study = parse_study({"kind": "hammer", "model": {"preset": "paper-rig", "constraint": 1}, "direction": "x", "fmax_hz": 10000})
    result = run_study(study)
    s = result.summary
    modes = result.item("modes")
    lon = [p for p in s["peaks"] if p["family"] == "longitudinal"][:2]
    fig, axes = plt.subplots(1, 2, figsize=(11, 4))
    order = np.argsort(modes.arrays["positions_m"])
    x = modes.arrays["positions_m"][order]
    for ax, p in zip(axes, lon):
        o = next(o for o in s["ods"] if abs(o["frequency_hz"] - p["frequency_hz"]) < 1e-6)
        v = np.array(o["values"])[order]
        j = int(np.argmin(np.abs(modes.arrays["frequency_hz"] - p["mode_frequency_hz"])))
        shape = modes.arrays["shapes"][j, order, 0]
        scale = (v @ shape) / (shape @ shape)
        mac = (v @ shape) ** 2 / ((v @ v) * (shape @ shape))
        numbers.setdefault("ods_mac", []).append({"peak_hz": p["frequency_hz"], "mode_hz": p["mode_frequency_hz"], "mac": float(mac)})
        ax.plot(x, v, "o-", label=f"ODS (Im H, Eq. 3) at {p['frequency_hz']:.0f} Hz")
        ax.plot(x, scale * shape, "k--", label=f"mode at {p['mode_frequency_hz']:.0f} Hz (x, scaled), MAC {mac:.3f}")
        ax.set_xlabel("position along the rail (m)")
        ax.set_ylabel("Im receptance, x (m/N)")
        ax.grid(True, alpha=0.3)
        ax.legend(fontsize=8)
    fig.suptitle("free rig rail (constraint 1), x impact at accelerometer 1")
    fig.tight_layout()
    fig.savefig(IMG / "frf_ods.png", dpi=110)
    plt.close(fig)

    # Dispersion points: x, y and z impacts on the free rail, peaks grouped by
    # the family of the nearest mode (paper Fig. 11a).
    fig, ax = plt.subplots(figsize=(7, 5))
    markers = {"longitudinal": "o", "vertical": "s", "lateral": "^", "torsion": "v", "other": "x"}
    points = {}
    for direction in ("x", "y", "z"):
        st = parse_study({"kind": "hammer", "model": {"preset": "paper-rig", "constraint": 1}, "direction": direction, "fmax_hz": 10000})
        for d in run_study(st).summary["dispersion"]:
            key = (d["family"], direction)
            points[key] = d
    c = np.sqrt(210e9 / 7850.0)
    for (family, direction), d in sorted(points.items()):
        ax.plot(d["wavenumber_rad_per_m"], d["frequency_hz"], markers.get(family, "x"), ls="-", lw=0.6,
                label=f"{family} ({direction} impact)")
    kk = np.linspace(0, 40, 50)
    ax.plot(kk, c * kk / (2 * np.pi), "k:", label="rod: f = c k / 2π, c = √(E/ρ)")
    ax.set_xlabel("wavenumber k = Nπ/L (rad/m)")
    ax.set_ylabel("frequency (Hz)")
    ax.set_title("dispersion points of the free rig rail (beam fidelity)")
    ax.grid(True, alpha=0.3)
    ax.legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(IMG / "frf_dispersion.png", dpi=110)
    plt.close(fig)
    lon_pts = points.get(("longitudinal", "x"))
    if lon_pts:
        k = np.array(lon_pts["wavenumber_rad_per_m"])
        numbers["dispersion_longitudinal_ratio_to_rod"] = (np.array(lon_pts["frequency_hz"]) / (c * k / (2 * np.pi))).round(5).tolist()


def main():
    IMG.mkdir(parents=True, exist_ok=True)
    numbers: dict = {}
    fig_impact_vs_modal_vs_direct(numbers)
    fig_truncation(numbers)
    fig_coherence(numbers)
    fig_ods_and_dispersion(numbers)
    print(json.dumps(numbers, indent=1))


if __name__ == "__main__":
    main()
