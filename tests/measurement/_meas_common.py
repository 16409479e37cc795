"""Constants and small synthetic tests shared by the measurement tests."""

from __future__ import annotations

#: The constraint whose longitudinal stiffness and damping the fit must find.
TRUE_STIFFNESS_N_PER_M = 3.0e7
TRUE_DAMPING_NS_PER_M = 300.0

RIG_MODEL = {
    "preset": "paper-rig",
    "constraint": 3,
    "custom_constraint": {
        "vertical_stiffness_n_per_m": 1.2e8,
        "vertical_damping_ns_per_m": 2000.0,
        "longitudinal_stiffness_n_per_m": TRUE_STIFFNESS_N_PER_M,
        "longitudinal_damping_ns_per_m": TRUE_DAMPING_NS_PER_M,
        "lateral_stiffness_n_per_m": 3.7e7,
        "lateral_damping_ns_per_m": 800.0,
    },
}

HAMMER = {
    "kind": "hammer",
    "model": RIG_MODEL,
    "direction": "x",
    "excitation_position": 1,
    "fmax_hz": 2500.0,
    "sample_rate_hz": 8192.0,
    "record_duration_s": 0.25,
    "impact_count": 3,
    "noise_fraction": 0.02,
    "seed": 0,
}


def small_records(n: int = 512, fs: float = 4096.0, impacts: int = 2, seed: int = 1):
    """A tiny synthetic test (force + two responses) for the reader checks."""
    import numpy as np

    rng = np.random.default_rng(seed)
    t = np.arange(n) / fs
    force = np.zeros((impacts, n))
    force[:, 20] = 100.0
    force[:, 21] = 50.0
    acc = np.zeros((impacts, 2, n))
    for j, f0 in enumerate((300.0, 700.0)):
        acc[:, j, 20:] = np.exp(-30.0 * t[: n - 20]) * np.sin(2 * np.pi * f0 * t[: n - 20])
    acc += 1e-3 * rng.standard_normal(acc.shape)
    rows = [{"position": 1, "direction": "x"}, {"position": 2, "direction": "x"}]
    return force, acc, fs, rows, {"position": 1, "direction": "x"}
