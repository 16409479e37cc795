"""Modal-superposition FRFs on an FE preset (coarse paper rig) against the direct sparse solve."""

from __future__ import annotations

import numpy as np

from railcorr.models import build_model
from railcorr.schema import RigModel
from railcorr.solvers.harmonic import direct_receptance, modal_receptance
from railcorr.solvers.modal import modal_analysis


def test_rig_driving_point_frf_with_residual_against_direct_solve():
    # Rig with pads (constraint 3, its discrete dampers), 20 mm elements,
    # vertical hit at accelerometer 1, 100 Hz-3 kHz, modes to 2 x 3 kHz. The
    # driving point is where truncation converges slowest (physics brief
    # section 5). Measured RMS relative errors: 0.8 % with the residual term,
    # 3.9 % without; 1.5 % and a factor 2.5 between them are asked.
    model = build_model(RigModel(constraint=3, element_length_m=0.02))
    modal = modal_analysis(model, 6000.0)
    out = model.readout_operator("z")[[0]]
    inp = model.displacement_operator([model.positions_m[0]], "z")
    f = np.geomspace(100.0, 3000.0, 40)
    direct = direct_receptance(model.K, model.M, model.C, out, inp, f)[0, 0]
    errors = {}
    for res in (False, True):
        h = modal_receptance(modal.frequency_hz, modal.shapes, out, inp, f, K=model.K, M=model.M, C=model.C, residual=res)[0, 0]
        errors[res] = float(np.sqrt(np.mean(np.abs(h - direct) ** 2 / np.abs(direct) ** 2)))
    assert errors[True] < 0.015
    assert errors[True] < errors[False] / 2.5
