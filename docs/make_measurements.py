"""Figures and numbers of docs/measurements.md: the round trip and the coverage check.

Run from the repository root: ``.venv/bin/python docs/make_measurements.py``
(about a minute on 2 cores). It runs the three example commands' studies
(examples/fit-rig-*.json) in-process, draws docs/img/measurement_fit.png, then
repeats simulate -> UFF -> import -> fit for four more noise seeds and prints
the error of each fitted value in standard errors.
"""

from __future__ import annotations

import json
import sys
import tempfile
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from railcorr.cli import main  # noqa: E402
from railcorr.results import read_item  # noqa: E402
from railcorr.schema import parse_study  # noqa: E402
from railcorr.studies import run_study  # noqa: E402

ROOT = Path(__file__).resolve().parent.parent
IMG = ROOT / "docs" / "img"
TRUE = {"model.custom_constraint.longitudinal_stiffness_n_per_m": 3.0e7,
        "model.custom_constraint.longitudinal_damping_ns_per_m": 300.0}


def round_trip(seed: int, work: Path) -> tuple[dict, object, Path]:
    hammer = json.loads((ROOT / "examples" / "fit-rig-hammer.json").read_text())
    hammer["seed"] = seed
    spec = work / f"hammer{seed}.json"
    spec.write_text(json.dumps(hammer))
    run_dir, imp = work / f"run{seed}", work / f"imported{seed}"
    assert main(["run", str(spec), "--out", str(run_dir)]) == 0
    assert main(["import", str(run_dir / "time_signals.uff"), "--model-spec",
                 str(ROOT / "examples" / "fit-rig-hammer.json"), "--out", str(imp)]) == 0
    fit = json.loads((ROOT / "examples" / "fit-rig-longitudinal.json").read_text())
    fit["measurement"] = {"path": str(imp)}
    result = run_study(parse_study(fit))
    return result.summary, result, imp


def main_() -> None:
    import contextlib
    import io

    rows = []
    with tempfile.TemporaryDirectory() as tmp:
        work = Path(tmp)
        for seed in (0, 1, 2, 3, 4):
            with contextlib.redirect_stdout(io.StringIO()):
                summary, result, imp = round_trip(seed, work)
            zs = []
            for p in summary["parameters"]:
                t = TRUE[p["path"]]
                zs.append((p["value"], 100 * (p["value"] / t - 1), p["std_error"], (p["value"] - t) / p["std_error"]))
            rows.append((seed, zs, summary))
            if seed == 0:
                item = result.item("fit_frf")
                meas_frf = read_item(imp, "frf")
                f = item.arrays["frequency_hz"]
                fig, ax = plt.subplots(2, 1, figsize=(7.5, 6), sharex=True, gridspec_kw={"height_ratios": [3, 1]})
                for name, style, label in (("receptance_m_per_n", "k-", "measured (simulated test, 2 % noise)"),
                                           ("receptance_initial_m_per_n", "C1--", "model, start (k x 1.5, c x 0.5)"),
                                           ("receptance_fitted_m_per_n", "C0-", "model, fitted")):
                    ax[0].semilogy(f, np.abs(item.arrays[name][0]), style, lw=1.0, label=label)
                ax[0].set_ylabel("|receptance| at position 1, x (m/N)")
                ax[0].legend(fontsize=8)
                ff = meas_frf.arrays["frequency_hz"]
                sel = (ff >= f[0]) & (ff <= f[-1])
                ax[1].plot(ff[sel], meas_frf.arrays["coherence"][0, sel], "k-", lw=0.8)
                ax[1].set_ylabel("coherence")
                ax[1].set_xlabel("frequency (Hz)")
                fig.tight_layout()
                IMG.mkdir(exist_ok=True)
                fig.savefig(IMG / "measurement_fit.png", dpi=110)
    for seed, zs, s in rows:
        (k, kp, ke, kz), (c, cp, ce, cz) = zs
        print(f"seed {seed}: k = {k:.6g} N/m ({kp:+.3f} %, se {ke:.3g}, {kz:+.2f} se); "
              f"c = {c:.5g} N s/m ({cp:+.3f} %, se {ce:.3g}, {cz:+.2f} se); cost {s['cost_initial']:.3g} -> "
              f"{s['cost_final']:.3g}, {s['iterations']} iterations, {s['evaluations']} evaluations "
              f"({s['reused_factorisations']} reused), {s['wall_time_s']:.1f} s")
    sys.stdout.flush()


if __name__ == "__main__":
    main_()
