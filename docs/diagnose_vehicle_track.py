"""What drives the longitudinal-force fluctuation per constraint: the diagnosis figure and numbers.

Run from the repository root: ``.venv/bin/python docs/diagnose_vehicle_track.py``
(about a minute on two cores with the track reductions in the disk cache).
It runs ``examples/constraint-comparison.json`` as a user would (the
defaults: paper start, non-steady contact, distributed seat) and plots the
``diagnosis`` block of each constraint (docs/img/vt_diagnosis.png,
docs/img/vt_diagnosis.json); docs/vehicle-track.md section 7a. Nothing is tuned.
"""

from __future__ import annotations

import json
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from railcorr.schema import parse_study  # noqa: E402
from railcorr.studies import run_study  # noqa: E402

IMG = Path(__file__).parent / "img"
PARTS = ("wheel", "rail_axial", "rail_bending_rotation", "rail_residual")


def main() -> None:
    study = parse_study(json.loads(Path("examples/constraint-comparison.json").read_text()))
    res = run_study(study)
    out = {}
    for r in res.summary["results"]:
        out[r["constraint"]] = {"rank": r["rank"], "longitudinal_force_rms_n": r["longitudinal_force"]["fluctuation_rms_n"],
                                "normal_force_rms_n": r["normal_force"]["fluctuation_rms_n"], **r["diagnosis"]}
    (IMG / "vt_diagnosis.json").write_text(json.dumps(out, indent=1))
    names = list(out)
    x = np.arange(len(names))
    fig, ax = plt.subplots(1, 2, figsize=(11, 4.2))
    w = 0.18
    for k, part in enumerate(PARTS):
        ax[0].bar(x + (k - 1.5) * w, [out[n]["creepage_fluctuation"][f"{part}_rms"] * 1e6 for n in names], w, label=part)
    ax[0].plot(x, [out[n]["creepage_fluctuation"]["total_rms"] * 1e6 for n in names], "kD", label="total creepage")
    ax[0].set_xticks(x, names)
    ax[0].set_ylabel("band-passed creepage RMS, 1e-6")
    ax[0].set_title("creepage fluctuation by part (20-80 mm)")
    ax[0].legend(fontsize=8)
    src = (("from_creepage_rms_n", "from creepage"), ("from_normal_force_rms_n", "from normal force"),
           ("linear_sum_rms_n", "sum (linear)"), ("actual_rms_n", "actual Fx"))
    for k, (key, label) in enumerate(src):
        ax[1].bar(x + (k - 1.5) * w, [out[n]["longitudinal_force_fluctuation_by_source"][key] for n in names], w, label=label)
    ax[1].set_xticks(x, names)
    ax[1].set_ylabel("band-passed longitudinal force RMS, N")
    ax[1].set_title("longitudinal force fluctuation by source\n(non-steady contact: replayed per input)", fontsize=9)
    ax[1].legend(fontsize=8)
    m = res.summary["method"]
    fig.suptitle(f"paper-track, 140 km/h, traction 0.15, mu 0.4, {study.run_length_m} m from {m['settle_m']} m; "
                 f"start {m['start']}, {m['tangential_contact']}, seat {m['seat']}", fontsize=9)
    fig.tight_layout()
    fig.savefig(IMG / "vt_diagnosis.png", dpi=110)
    plt.close(fig)
    print(json.dumps(out, indent=1))


if __name__ == "__main__":
    main()
