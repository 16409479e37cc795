"""Shared fixture: one simulated rig hammer test, exported as UFF 58 and imported back.

Cheap on purpose (CI budget): the paper rig with a custom constraint, FRFs to
2.5 kHz (the rigid-body longitudinal mode of the rail on its fastenings near
1.2 kHz and the first longitudinal rail mode near 2 kHz are in the band),
8192 Hz sampling, 0.25 s records, three impacts, 2 % measurement noise.
"""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from _meas_common import HAMMER, RIG_MODEL

@pytest.fixture(scope="session")
def simulated_test(tmp_path_factory) -> dict:
    """``railcorr run`` of the hammer test, then ``railcorr import`` of its time_signals.uff."""
    from railcorr.cli import main

    root = tmp_path_factory.mktemp("measurement")
    spec = root / "hammer.json"
    spec.write_text(json.dumps(HAMMER))
    run_dir = root / "run"
    assert main(["run", str(spec), "--out", str(run_dir)]) == 0
    model_spec = root / "model.json"
    model_spec.write_text(json.dumps(RIG_MODEL))
    import_dir = root / "imported"
    assert main(["import", str(run_dir / "time_signals.uff"), "--name", "round trip",
                 "--model-spec", str(model_spec), "--out", str(import_dir)]) == 0
    return {"root": root, "run": run_dir, "imported": import_dir, "uff": run_dir / "time_signals.uff"}
