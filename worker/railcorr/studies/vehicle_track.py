"""Steps 1 and 4 of the methodology: the rolling wheel, its forces and the wear it leaves.

``run`` (kind ``vehicle_track``) builds the track (``railcorr.models``), its
modes up to ``mode_fmax_hz`` (``railcorr.solvers.modal``), reduces it
(:func:`railcorr.solvers.transient.reduction_from_modes`), rolls the wheel
from position O over ``run_length_m`` (:func:`~railcorr.solvers.transient.simulate`)
and post-processes forces and wear (:mod:`railcorr.post.corrugation`,
:mod:`railcorr.post.wear`). ``run_comparison`` (kind
``constraint_comparison``) does this once per longitudinal constraint and
ranks them by the fluctuation of the longitudinal force.

Analysis window: the first ``SETTLE_M`` after O (the wheel's start-up) and
the last ``END_MARGIN_M`` (rail points there have not crossed the whole
patch yet) are left out of fluctuations, spectra and the result items; the
band-pass filters run over the record from O before the window is cut.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from ..contact.hertz import RAIL_54E1_CROWN_RADIUS_M, wheel_rail_hertz
from ..models.vehicle import vehicle_parameters
from ..post.corrugation import bandpass, dominant_peaks, match_modes, resample_uniform, wavelength_psd
from ..post.wear import differential_wear_m, wear_depth_m
from ..results import ResultItem, StudyResult
from ..solvers.transient import ContactParameters, WearGrid, reduction_from_modes, simulate
from . import Progress, ShouldStop, check_stop, scaled

#: Distance after O left out of the analysis (wheel start-up), m.
SETTLE_M = 0.1
#: Distance before the end of the run left out (patch not yet fully crossed), m.
END_MARGIN_M = 0.02
#: Sampling step of the analysed signals and of the wear grid along x, m.
SAMPLE_M = 0.5e-3
#: Sampling step of the mode-shape tables along the rail, m.
SHAPE_GRID_M = 1e-3
#: Modes whose railhead-top shapes (x and z) stay below this fraction of the
#: largest one along the run are not excited by the wheel (lateral and torsion
#: modes of the symmetric rail) and are dropped from the time stepping.
PARTICIPATION_FLOOR = 1e-6


def creep_sensitivities(contact: ContactParameters, veh, speed_m_per_s: float) -> dict[str, float]:
    """Slopes of the FASTSIM creep force at the steady operating point (static load, set traction).

    ``dfx_dxi_n`` (N per unit creepage) and ``dfx_dnormal`` (N/N, at fixed
    creepage: the patch grows as N^(1/3) and the friction bound mu N with it),
    by central differences of 1e-3 relative size (the force is smooth there:
    partial slip, |Fx| / mu N = traction / friction < 1).
    """
    from ..contact.fastsim import fastsim
    from ..solvers.transient import steady_creepage

    load = veh.static_wheel_load_n
    fx0 = veh.driving_torque_n_m / veh.wheel_radius_m
    xi0 = steady_creepage(contact, load, fx0, speed_m_per_s, veh.nominal_spin_per_m)
    spin = veh.nominal_spin_per_m * (1.0 - xi0)

    def force(normal: float, xi: float) -> float:
        a, b = contact.hertz.semi_axes_m(normal)
        return fastsim(a, b, normal, xi, 0.0, spin, contact.friction_coefficient, contact.shear_modulus_pa,
                       contact.poisson_ratio, speed_m_per_s, contact.grid_nx, contact.grid_ny).fx_n

    dxi = 1e-3 * abs(xi0)
    dn = 1e-3 * load
    return {
        "steady_creepage": xi0,
        "dfx_dxi_n": (force(load, xi0 + dxi) - force(load, xi0 - dxi)) / (2 * dxi),
        "dfx_dnormal": (force(load + dn, xi0) - force(load - dn, xi0)) / (2 * dn),
    }


def creepage_diagnosis(res, x0_m: float, speed_m_per_s: float, radius_m: float, window_m: tuple[float, float],
                       sens: dict[str, float]) -> dict[str, Any]:
    """What drives the longitudinal force fluctuation (20-80 mm band) in one run.

    The creepage is split exactly into the parts that make it up,
    ``xi = wheel + rail_axial + rail_bending_rotation + rail_residual``:

    * ``wheel`` = (V - omega R) / V: the wheel's rotation (its vertical motion
      has no longitudinal velocity at the contact point below the axle);
    * ``rail_axial`` = -u_dot / V: the neutral-axis (compression) velocity of
      the rail at the contact, d/dt at fixed x;
    * ``rail_bending_rotation`` = -h theta_y_dot / V: the bending rotation
      times the head offset (for a steady moving load this is -h w'' of the
      rail under the wheel, its surface bending strain);
    * ``rail_residual``: the quasi-static part of the truncated modes.

    Each part is band-passed like the forces; ``*_rms`` is its RMS and
    ``share`` its projection on the total band-passed creepage (the shares
    sum to 1; a negative share means it cancels part of the others).
    The force is split to first order,
    ``dFx = dFx/dxi * xi_bp + dFx/dN * N_bp``; ``linear_sum_rms_n`` against
    ``actual_rms_n`` tells how well this linear view holds.
    """
    x_rel = res["x_m"] - x0_m
    lo, hi = window_m
    v = speed_m_per_s
    surface = res["rail_surface_x_velocity_m_per_s"]
    axial = res["rail_axial_x_velocity_m_per_s"]
    rotation = res["rail_rotation_x_velocity_m_per_s"]
    parts_t = {
        "wheel": (v - res["wheel_angular_speed_rad_per_s"] * radius_m) / v,
        "rail_axial": -axial / v,
        "rail_bending_rotation": -rotation / v,
        "rail_residual": -(surface - axial - rotation) / v,
    }

    def band(values: np.ndarray) -> np.ndarray:
        xs, sig = resample_uniform(x_rel, values, SAMPLE_M, 0.0, hi)
        return bandpass(sig, SAMPLE_M)[xs >= lo - 1e-12]

    parts = {k: band(val) for k, val in parts_t.items()}
    total = band(res["creepage"])
    norm = float(np.dot(total, total)) or 1.0
    rms = lambda a: float(np.sqrt(np.mean(a**2)))  # noqa: E731
    creep = {f"{k}_rms": rms(val) for k, val in parts.items()}
    creep["total_rms"] = rms(total)
    creep["share"] = {k: float(np.dot(val, total)) / norm for k, val in parts.items()}
    fx = band(res["longitudinal_force_n"])
    normal = band(res["normal_force_n"])
    from_creep = sens["dfx_dxi_n"] * total
    from_normal = sens["dfx_dnormal"] * normal
    fnorm = float(np.dot(fx, fx)) or 1.0
    force = {
        "actual_rms_n": rms(fx),
        "from_creepage_rms_n": rms(from_creep),
        "from_normal_force_rms_n": rms(from_normal),
        "linear_sum_rms_n": rms(from_creep + from_normal),
        "share": {"creepage": float(np.dot(from_creep, fx)) / fnorm,
                  "normal_force": float(np.dot(from_normal, fx)) / fnorm},
        "dfx_dxi_n": sens["dfx_dxi_n"],
        "dfx_dnormal": sens["dfx_dnormal"],
    }
    return {"creepage_fluctuation": creep, "longitudinal_force_fluctuation_by_source": force}


def _constraint_label(constraint: Any) -> str:
    if isinstance(constraint, str):
        return constraint
    k = constraint.stiffness_n_per_m
    c = constraint.damping_ns_per_m
    return f"custom-{k:.3g}N_per_m-{c:.3g}Ns_per_m"


def _reduce(model, modal, x_start_m: float, x_end_m: float, fmax_hz: float, patch_half_length_m: float | None):
    reduction = reduction_from_modes(
        modal.frequency_hz, modal.shapes, model.C, model.displacement_operator, x_start_m, x_end_m,
        SHAPE_GRID_M, loss_factor=model.loss_factor, patch_half_length_m=patch_half_length_m,
        stiffness_matrix=model.K,
    )
    size = np.maximum(np.abs(reduction.shapes_z).max(axis=0), np.abs(reduction.shapes_x).max(axis=0))
    keep = size > PARTICIPATION_FLOOR * size.max()
    reduction = reduction.subset(keep)
    reduction.info.update({"modes_total": int(len(modal.frequency_hz)), "modes_kept": int(keep.sum()),
                           "mode_fmax_hz": fmax_hz})
    return reduction


def simulate_track(study, model_spec, progress: Progress, should_stop: ShouldStop) -> dict[str, Any]:
    """Build, reduce, roll and post-process one track; returns summary blocks, items and raw parts."""
    from ..models import build_model
    from ..solvers.modal import modal_analysis

    progress(0.0, "assembling")
    model = build_model(model_spec)
    check_stop(should_stop)
    modal = modal_analysis(model, study.mode_fmax_hz, progress=scaled(progress, 0.02, 0.3))
    check_stop(should_stop)
    x0 = float(model.origin_x_m)
    run = float(study.run_length_m)
    lo, hi = model.rail_x_range_m
    margin = 0.05
    if x0 + run + margin > hi:
        raise ValueError(f"run_length_m: the run must end {margin} m before the rail end at {hi - x0:.3f} m from O")
    veh = vehicle_parameters(study.vehicle, study.traction_coefficient)
    spec = model_spec
    e, nu = spec.young_modulus_pa, spec.poisson_ratio
    hertz = wheel_rail_hertz(study.vehicle.wheel_radius_m, RAIL_54E1_CROWN_RADIUS_M, e, nu)
    a_static = hertz.semi_axes_m(veh.static_wheel_load_n)[0]
    track = _reduce(model, modal, max(lo, x0 - margin), x0 + run + margin, study.mode_fmax_hz, a_static)
    progress(0.32, "reducing the track")

    contact = ContactParameters(hertz, study.friction_coefficient, e / (2 * (1 + nu)), nu)
    b_static = hertz.semi_axes_m(veh.static_wheel_load_n)[1]
    grid = WearGrid(x0, SAMPLE_M, int(np.floor(run / SAMPLE_M)) + 1, np.linspace(-b_static, b_static, 11))
    speed = study.speed_m_per_s
    res = simulate(track, veh, contact, speed, x0, run, study.time_step_s, wear_grid=grid,
                   progress=scaled(progress, 0.32, 0.95), should_stop=should_stop)
    progress(0.95, "post-processing")

    # --- signals over distance from O, resampled uniformly. Band-passes run
    # over the whole record (so their edge transients fall mostly in the
    # start-up part) and are then cut to the analysis window.
    x_rel = res["x_m"] - x0
    a0, a1 = SETTLE_M, run - END_MARGIN_M
    xs_all, normal_all = resample_uniform(x_rel, res["normal_force_n"], SAMPLE_M, 0.0, a1)
    _, long_all = resample_uniform(x_rel, res["longitudinal_force_n"], SAMPLE_M, 0.0, a1)
    _, creep_all = resample_uniform(x_rel, res["creepage"], SAMPLE_M, 0.0, a1)
    _, lateral_all = resample_uniform(x_rel, res["lateral_force_n"], SAMPLE_M, 0.0, a1)
    work_centre = res.frictional_work_j_per_m2[len(grid.y_m) // 2]
    wear_all = wear_depth_m(work_centre, study.wear_coefficient_m2_per_n)
    xw_all = grid.x_m - x0
    upto = xw_all <= a1 + 1e-12
    xw_all, wear_all = xw_all[upto], wear_all[upto]
    diff_all = differential_wear_m(wear_all, SAMPLE_M)
    win = xs_all >= a0 - 1e-12
    winw = xw_all >= a0 - 1e-12
    xs, normal, longitudinal, creep = xs_all[win], normal_all[win], long_all[win], creep_all[win]
    lateral = lateral_all[win]
    xw, wear, diff = xw_all[winw], wear_all[winw], diff_all[winw]
    bp = {
        "normal": bandpass(normal_all, SAMPLE_M)[win],
        "longitudinal": bandpass(long_all, SAMPLE_M)[win],
        "wear": bandpass(diff_all, SAMPLE_M)[winw],
    }
    rms = {key: float(np.sqrt(np.mean(val**2))) for key, val in bp.items()}
    lam, psd_n = wavelength_psd(bp["normal"], SAMPLE_M)
    _, psd_l = wavelength_psd(bp["longitudinal"], SAMPLE_M)
    lam_w, psd_w = wavelength_psd(bp["wear"], SAMPLE_M)
    peaks_l = dominant_peaks(lam, psd_l, speed)
    peaks_n = dominant_peaks(lam, psd_n, speed)
    peaks_w = dominant_peaks(lam_w, psd_w, speed)
    # The sleepers excite the wheel parametrically at V / spacing and its
    # harmonics; the order tells whether a peak sits on one (an integer).
    sleeper_hz = speed / model_spec.sleeper_spacing_m
    for peak in (*peaks_l, *peaks_n, *peaks_w):
        peak["sleeper_passing_order"] = peak["frequency_hz"] / sleeper_hz
    # One Hann segment over the window: bins of v / L in frequency.
    resolution_hz = speed / (xs[-1] - xs[0])
    matches = match_modes(peaks_l, modal.frequency_hz, modal.families, tolerance_hz=resolution_hz)
    diagnosis = creepage_diagnosis(res, x0, speed, study.vehicle.wheel_radius_m, (a0, a1),
                                   creep_sensitivities(contact, veh, speed))
    blocks = {
        "diagnosis": diagnosis,
        "longitudinal_force": {"mean_n": float(np.mean(longitudinal)), "fluctuation_rms_n": rms["longitudinal"],
                               "peaks": peaks_l},
        "normal_force": {"mean_n": float(np.mean(normal)), "fluctuation_rms_n": rms["normal"], "peaks": peaks_n},
        "wear": {"mean_m": float(np.mean(wear)), "fluctuation_rms_m": rms["wear"], "peaks": peaks_w},
        "spectral_resolution_hz": resolution_hz,
        "sleeper_passing_hz": sleeper_hz,
    }
    signals = {
        "x_m": xs,
        "normal_force_n": normal,
        "longitudinal_force_n": longitudinal,
        "normal_force_bandpassed_n": bp["normal"],
        "longitudinal_force_bandpassed_n": bp["longitudinal"],
        "creepage": creep,
        "lateral_force_n": lateral,
    }
    wear_arrays = {
        "x_m": xw,
        "wear_m": wear,
        "differential_wear_m": diff,
        "differential_wear_bandpassed_m": bp["wear"],
    }
    spectrum = {
        "wavelength_m": lam,
        "normal_force_psd_n2_m": psd_n,
        "longitudinal_force_psd_n2_m": psd_l,
        "differential_wear_psd_m2_m": np.interp(lam, lam_w[::-1], psd_w[::-1]) if len(lam_w) != len(lam) else psd_w,
    }
    lf = [f for f, fam in zip(modal.frequency_hz, modal.families) if fam == "longitudinal"]
    return {
        "blocks": blocks, "matches": matches, "signals": signals, "wear": wear_arrays, "spectrum": spectrum,
        "wear_map": {"x_m": grid.x_m - x0, "y_m": grid.y_m,
                     "wear_m": wear_depth_m(res.frictional_work_j_per_m2, study.wear_coefficient_m2_per_n)},
        "longitudinal_modes_hz": np.asarray(lf), "transient": res, "track": track, "model": model,
        "modal": modal,
    }


def _items(parts: dict[str, Any], suffix: str = "") -> list[ResultItem]:
    sig_cols = [k for k in parts["signals"] if k != "x_m"]
    wear_cols = [k for k in parts["wear"] if k != "x_m"]
    items = [
        ResultItem(f"contact_forces{suffix}", "signals", dict(parts["signals"]),
                   {"axis": "x_m", "columns": sig_cols,
                    "description": "Contact forces on the wheel along the rail from position O (x_m), raw and "
                                   "20-80 mm band-passed; creepage = (wheel - railhead surface velocity) / V; "
                                   "lateral force from the spin of the coned tread (not fed back)."}),
        ResultItem(f"wear{suffix}", "signals", dict(parts["wear"]),
                   {"axis": "x_m", "columns": wear_cols,
                    "description": "Rail wear depth on the running-band centre line (paper Eq. 1), initial "
                                   "differential wear (wear minus its > 200 mm trend) and its 20-80 mm band-pass."}),
    ]
    return items


def run(study, progress: Progress, should_stop: ShouldStop) -> StudyResult:
    """Kind ``vehicle_track``: one wheel over ``study.model`` (see the module docstring)."""
    parts = simulate_track(study, study.model, progress, should_stop)
    items = _items(parts)
    peaks_meta = {"longitudinal_force": parts["blocks"]["longitudinal_force"]["peaks"],
                  "normal_force": parts["blocks"]["normal_force"]["peaks"],
                  "wear": parts["blocks"]["wear"]["peaks"]}
    items.append(ResultItem("spectrum", "spectrum", dict(parts["spectrum"]),
                            {"axis": "wavelength_m", "columns": [k for k in parts["spectrum"] if k != "wavelength_m"],
                             "peaks": peaks_meta, "speed_m_per_s": study.speed_m_per_s,
                             "longitudinal_modes_hz": parts["longitudinal_modes_hz"].tolist(),
                             "description": "Welch PSD over wavelength of the band-passed signals."}))
    items.append(ResultItem("mode_matches", "table", {}, {"rows": parts["matches"],
                            "description": "Longitudinal-force peaks (f = v / lambda) and the nearest longitudinal "
                                           "compression mode of the same track."}))
    wm = parts["wear_map"]
    items.append(ResultItem("wear_map", "signals", {"x_m": wm["x_m"], "y_m": wm["y_m"], "wear_m": wm["wear_m"]},
                            {"axis": "x_m", "columns": [], "rows": [{"y_m": float(y)} for y in wm["y_m"]],
                             "description": "Wear depth (ny, nx) across the running band (y_m) along the rail."}))
    track = parts["track"]
    summary = dict(parts["blocks"])
    summary["analysis_window_m"] = [SETTLE_M, study.run_length_m - END_MARGIN_M]
    summary["mode_matches"] = parts["matches"]
    summary["modes_kept"] = track.info.get("modes_kept")
    summary["steps"] = parts["transient"].steps
    # the quasi-static moving state the run starts from (creepage, approach,
    # rail top, residual flexibilities, rail surface velocity V h w'' etc.), SI
    summary["start_state"] = {k: float(v) for k, v in parts["transient"].initial.items()}
    summary["simulated_m"] = study.run_length_m
    return StudyResult(summary=summary, items=items)


def _substep(progress: Progress, index: int, count: int, label: str) -> Progress:
    """Progress of constraint ``index`` of ``count``, its phase named: "type-II (2 of 3): time stepping 40 %"."""
    inner = scaled(progress, index / count, (index + 1) / count)

    def report(fraction: float, phase: str) -> None:
        pct = round(100 * min(max(fraction, 0.0), 1.0))
        inner(fraction, f"{label} ({index + 1} of {count}): {phase} {pct} %")

    return report


def run_comparison(study, progress: Progress, should_stop: ShouldStop) -> StudyResult:
    """Kind ``constraint_comparison``: the same run under each longitudinal constraint, ranked."""
    results = []
    items: list[ResultItem] = []
    rows = []
    count = len(study.constraints)
    for i, constraint in enumerate(study.constraints):
        check_stop(should_stop)
        label = _constraint_label(constraint)
        spec = study.model.model_copy(update={"longitudinal": constraint})
        parts = simulate_track(study, spec, _substep(progress, i, count, label), should_stop)
        blocks = parts["blocks"]
        results.append({"constraint": label, "diagnosis": blocks["diagnosis"],
                        "longitudinal_force": blocks["longitudinal_force"],
                        "normal_force": blocks["normal_force"], "wear": blocks["wear"],
                        "mode_matches": parts["matches"]})
        items.extend(_items(parts, f"_{label}"))
        rows.append({"constraint": label,
                     "longitudinal_force_fluctuation_rms_n": blocks["longitudinal_force"]["fluctuation_rms_n"],
                     "normal_force_fluctuation_rms_n": blocks["normal_force"]["fluctuation_rms_n"],
                     "differential_wear_fluctuation_rms_m": blocks["wear"]["fluctuation_rms_m"]})
    order = sorted(range(count), key=lambda j: rows[j]["longitudinal_force_fluctuation_rms_n"])
    for rank, j in enumerate(order, start=1):
        rows[j]["rank"] = rank
        results[j]["rank"] = rank
    items.append(ResultItem("comparison", "table", {}, {"rows": rows,
                            "description": "Fluctuation (RMS of the 20-80 mm band-passed signal) per constraint; "
                                           "rank 1 = smallest longitudinal-force fluctuation."}))
    ranking = [rows[j]["constraint"] for j in order]
    return StudyResult(summary={"results": results, "ranking": ranking,
                                "ranking_by": "longitudinal_force.fluctuation_rms_n (smallest first)"}, items=items)
