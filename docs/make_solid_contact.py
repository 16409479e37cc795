"""The indentation table of docs/solid.md ("Indentation under the wheel").

Run: ``.venv/bin/python docs/make_solid_contact.py`` (about 8 min on 2 cores,
cold disk cache). A 4-span type-II track in solid fidelity: section quads of
30, 20, 15 and 10 mm on 10 mm stations, 10 mm quads on 5 mm stations (the
track's stations are equally spaced at a divisor of 10 mm,
``solid_track.station_spacing_m``), fixed-interface cut-off 16 kHz, and the
10 mm mesh at 32 kHz; the beam preset as the check of the method. Prints
the markdown table (nm/N).
"""

from __future__ import annotations

import os
import time

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

from railcorr.contact.hertz import RAIL_54E1_CROWN_RADIUS_M, wheel_rail_hertz  # noqa: E402
from railcorr.models import build_model  # noqa: E402
from railcorr.models.solid_contact import local_indentation  # noqa: E402
from railcorr.schema import TrackModel  # noqa: E402

BASE = {"preset": "paper-track", "span_count": 4, "longitudinal": "type-II"}
#: (fidelity, section quad edge m, station spacing m, fixed-interface cut-off Hz)
CASES = [("beam", None, None, None), ("solid", 0.03, 0.01, 16000.0), ("solid", 0.02, 0.01, 16000.0),
         ("solid", 0.015, 0.01, 16000.0), ("solid", 0.01, 0.01, 16000.0), ("solid", 0.01, 0.005, 16000.0),
         ("solid", 0.01, 0.01, 32000.0)]


def main() -> None:
    spec0 = TrackModel(**BASE)
    q = 10450.0 * 9.81
    hertz = wheel_rail_hertz(0.46, RAIL_54E1_CROWN_RADIUS_M, spec0.young_modulus_pa, spec0.poisson_ratio)
    a0 = hertz.semi_axes_m(q)[0]
    print(f"contact filter half-length a0 = {a0 * 1e3:.2f} mm; linearised Hertz compliance 2 delta / 3Q = "
          f"{2 * hertz.approach_m(q) / (3 * q) * 1e9:.3f} nm/N")
    print("| model | quads / stations (mm) | fixed-interface (kHz) | chain dofs | raw z | local z | structural z | raw x "
          "| local x | structural x | build (s) |")
    print("|---|---|---|---|---|---|---|---|---|---|---|")
    for fidelity, edge, dx, fi in CASES:
        extra = {"fidelity": fidelity}
        if edge is not None:
            extra.update(solid_section_edge_m=edge, solid_station_spacing_m=dx, solid_fixed_interface_hz=fi)
        t = time.time()
        model = build_model(TrackModel(**{**BASE, **extra}))
        built = time.time() - t
        c = local_indentation(model, a0)
        nm = {k: 1e9 * v for k, v in c.items() if k.startswith(("raw", "smooth", "local")) and isinstance(v, float)}
        mesh = "10 (beam elements)" if edge is None else f"{edge * 1e3:g} / {dx * 1e3:g}"
        print(f"| {fidelity} | {mesh} | {'-' if fi is None else f'{fi / 1e3:g}'} | {model.K.shape[0]} | "
              f"{nm['raw_z']:.3f} | {nm['local_z']:.3f} | {nm['smooth_z']:.3f} | {nm['raw_x']:.3f} | "
              f"{nm['local_x']:.3f} | {nm['smooth_x']:.3f} | {built:.0f} |", flush=True)


if __name__ == "__main__":
    main()
