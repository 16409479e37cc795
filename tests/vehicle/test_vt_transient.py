"""The moving-wheel transient against closed-form results and its own convergence."""

import math
import sys
from pathlib import Path

import numpy as np
import pytest

sys.path.insert(0, str(Path(__file__).parent))
from _vt_beam_track import BeamTrack  # noqa: E402

from railcorr.contact import wheel_rail_hertz  # noqa: E402
from railcorr.models.vehicle import vehicle_parameters  # noqa: E402
from railcorr.schema import Vehicle  # noqa: E402
from railcorr.solvers.transient import (  # noqa: E402
    ContactParameters,
    WearGrid,
    reduction_from_modes,
    rigid_track,
    simulate,
)

E, NU = 210e9, 0.3
G = E / (2 * (1 + NU))
SPEED = 140 / 3.6


@pytest.fixture(scope="module")
def contact():
    return ContactParameters(wheel_rail_hertz(0.46), 0.4, G, NU)


@pytest.fixture(scope="module")
def vehicle():
    return vehicle_parameters(Vehicle(), 0.15)


def test_rigid_rail_gives_constant_forces_and_uniform_wear(contact, vehicle):
    # On a rigid continuous rail, starting from the steady state, nothing can
    # excite the wheel: forces stay at Q and mu_t Q and the frictional work
    # is the same at every rail point away from the ends of the run.
    load = vehicle.static_wheel_load_n
    b = contact.hertz.semi_axes_m(load)[1]
    grid = WearGrid(0.0, 0.5e-3, 1001, np.linspace(-b, b, 41))
    r = simulate(rigid_track(0.0, 1.0), vehicle, contact, SPEED, 0.0, 0.5, 2e-6, wear_grid=grid)
    assert np.allclose(r["normal_force_n"], load, rtol=1e-12)
    assert np.allclose(r["longitudinal_force_n"], 0.15 * load, rtol=1e-9)
    w = r.frictional_work_j_per_m2
    x = r.wear_grid.x_m
    inner = (x > 0.02) & (x < 0.48)  # a patch length (~15 mm) away from start and stop
    centre = w[len(r.wear_grid.y_m) // 2, inner]
    assert centre.mean() > 0
    # Linear interpolation of the power density between cell centres leaves a
    # ripple of ~0.1 % from sampling the trailing-edge release (half a cell,
    # ~0.45 mm) at V dt = 78 um; its wavelengths are below 1 mm, far outside
    # the 20-80 mm band. Bound: 0.5 %.
    assert centre.std() / centre.mean() < 5e-3
    # ... and nothing of it reaches the corrugation band: the band-passed
    # differential wear is below 1e-4 of the wear (measured 6e-5, most of it
    # the filters' edge transients on this 0.46 m record; the ripple itself
    # lies at sub-millimetre wavelengths). On the real track the band-passed
    # differential wear is ~6e-3 of the wear, 100 times more.
    from railcorr.post.corrugation import bandpass
    from railcorr.post.wear import differential_wear_m

    dx = r.wear_grid.dx_m
    diff_bp = bandpass(differential_wear_m(centre, dx), dx)
    assert np.sqrt(np.mean(diff_bp**2)) < 1e-4 * centre.mean()
    # Steady rolling: the work per rail point equals the frictional power of the
    # strip integrated over the time it takes to cross it; summed across the
    # running band it is P / V per metre of rail (J/m); with 32 cells along x the
    # end-cell quadrature of the peaked slip density differs by O(1/nx), and the trapezoidal
    # y quadrature over 41 rows of a density that vanishes at |y| = b (a few
    # per cent; 5 % bound).
    power = (r["frictional_work_j"][-1] - r["frictional_work_j"][0]) / (r["time_s"][-1] - r["time_s"][0])
    dy = r.wear_grid.y_m[1] - r.wear_grid.y_m[0]
    per_metre = np.trapezoid(w[:, inner].mean(axis=1), dx=dy)
    assert per_metre == pytest.approx(power / SPEED, rel=0.05)


def test_moving_load_on_winkler_beam_static_limit(contact):
    # Infinite Euler-Bernoulli beam on a Winkler foundation (Hetenyi; Fryba,
    # Vibration of solids and structures under moving loads, ch. 6): under a
    # point load F the deflection is w0 = F beta / (2 k), beta = (k / 4EI)^(1/4),
    # and a load moving at V << V_cr gives the same. The beam is 10 m long and
    # the load stays > 4.5 m (beta * 4.5 = 6.7) from the ends, so the end effect
    # is below exp(-6.7) ~ 0.1 %.
    ei, k = 4.9e6, 1.0e8
    beam = BeamTrack(length_m=10.0, element_m=0.05, ei=ei, kz_per_m2=k)
    f, phi = beam.modes(5000.0)
    red = reduction_from_modes(f, phi, beam.C, beam.displacement_operator, 4.5, 5.5, 1e-3)
    veh = vehicle_parameters(Vehicle(), 0.0)
    r = simulate(red, veh, contact, 2.0, 4.9, 0.2, 1e-5)
    load = veh.static_wheel_load_n
    beta = (k / (4 * ei)) ** 0.25
    w0 = load * beta / (2 * k)
    # Modes to 5 kHz capture 99.7 % of the static flexibility at the load point
    # (the rest is the truncation, checked below); 0.5 % covers it.
    assert -r["rail_z_m"][-1] == pytest.approx(w0, rel=5e-3)
    d = beam.displacement_operator([5.1], "z")
    truncated = float(np.sum(np.asarray(d @ phi)[0] ** 2 / (2 * np.pi * f) ** 2)) * load
    # The quasi-static response equals the truncated modal flexibility (0.1 %).
    assert -r["rail_z_m"][-1] == pytest.approx(truncated, rel=1e-3)
    assert r["normal_force_n"][-1] == pytest.approx(load, rel=1e-3)


def test_residual_correction_makes_the_static_limit_exact(contact):
    # With the static (residual) correction the quasi-static deflection no
    # longer depends on the truncation: modes to only 2 kHz (the plain
    # truncation misses ~1 % there) reproduce w0 = F beta / 2k. What is left is
    # the finite-beam end effect (< 0.1 %, see above) and the slow motion
    # (V = 2 m/s: (V/V_cr)^2 ~ 1e-5); bound 0.2 %.
    ei, k = 4.9e6, 1.0e8
    beam = BeamTrack(length_m=10.0, element_m=0.05, ei=ei, kz_per_m2=k)
    f, phi = beam.modes(2000.0)
    red = reduction_from_modes(f, phi, beam.C, beam.displacement_operator, 4.5, 5.5, 1e-3, stiffness_matrix=beam.K)
    assert red.residual_z.min() > 0.0
    veh = vehicle_parameters(Vehicle(), 0.0)
    r = simulate(red, veh, contact, 2.0, 4.9, 0.2, 1e-5)
    beta = (k / (4 * ei)) ** 0.25
    w0 = veh.static_wheel_load_n * beta / (2 * k)
    assert -r["rail_z_m"][-1] == pytest.approx(w0, rel=2e-3)


@pytest.fixture(scope="module")
def discrete_track():
    # Discretely supported rail (0.6 m spacing, supports at the foot): the
    # wheel sees the parametric excitation of the supports, so forces vary.
    beam = BeamTrack(length_m=6.0, element_m=0.02, kz_per_m2=1e6, kx_per_m2=1e3, support_spacing_m=0.6)
    f, phi = beam.modes(16000.0)
    # The configuration of the studies: contact filter over the static patch
    # half-length (7.2 mm) and the vertical residual correction.
    return reduction_from_modes(f, phi, beam.C, beam.displacement_operator, 1.5, 4.5, 1e-3,
                                patch_half_length_m=0.0072, stiffness_matrix=beam.K)


def test_energy_balance(discrete_track, contact, vehicle):
    r = simulate(discrete_track.truncated(4000.0), vehicle, contact, SPEED, 1.8, 0.6, 2e-6)
    eb = r.energy_balance()
    residual = eb["work_in_j"] - eb["stored_change_j"] - eb["dissipated_j"]
    scale = np.abs(eb["dissipated_j"][-1]) + np.abs(eb["stored_change_j"]).max()
    # Symplectic Euler conserves a modified energy that differs from the true
    # one by O(omega dt) of the vibration energy (omega dt = 0.05 at 4 kHz).
    # The run starts from the quasi-static moving state (modal velocities
    # V dq/dX, not zero), so that difference shows as an early offset:
    # measured 1.1e-3 of the energies about 200 steps in, ~1e-4 at the end.
    assert np.abs(residual).max() < 2e-3 * scale
    assert np.abs(residual[-1]) < 3e-4 * scale
    # Creep dissipation (-Fx xi V) and FASTSIM's frictional work (sum tau s dA dt)
    # agree to the elastic energy carried through the patch (< 5 %).
    assert r["frictional_work_j"][-1] == pytest.approx(r["contact_dissipation_j"][-1], rel=0.05)


def test_time_step_convergence(discrete_track, contact, vehicle):
    track = discrete_track.truncated(4000.0)
    runs = [simulate(track, vehicle, contact, SPEED, 1.8, 0.3, dt) for dt in (4e-6, 2e-6, 1e-6)]
    rms = [np.std(r["longitudinal_force_n"]) for r in runs]
    # First-order scheme: halving dt halves the change; the default 2 us is
    # within 0.1 % of the 1 us result for the force fluctuation.
    assert abs(rms[1] - rms[2]) < 1e-3 * rms[2]
    assert abs(rms[1] - rms[2]) <= abs(rms[0] - rms[1]) * 1.01


def test_modal_truncation_convergence(discrete_track, contact, vehicle):
    fmax = (2000.0, 4000.0, 8000.0, 16000.0)
    runs = [simulate(discrete_track.truncated(fm), vehicle, contact, SPEED, 1.8, 0.3, 2e-6) for fm in fmax]
    # As in the studies, the first centimetres (the start from the quasi-static
    # moving state, whose settling depends on the modes kept) are left out.
    late = [r["x_m"] >= 1.85 for r in runs]
    normal = np.array([np.std(r["normal_force_n"][k]) for r, k in zip(runs, late)])
    longitudinal = np.array([np.std(r["longitudinal_force_n"][k]) for r, k in zip(runs, late)])
    # This Euler-Bernoulli test rail has no shear flexibility, so its high
    # modes keep adding local compliance and head-rotation (u - h w') and the
    # longitudinal force converges slowly (the Timoshenko rail of the real
    # model converges faster, see docs/vehicle-track.md). Doubling 8 -> 16 kHz
    # changes the normal-force fluctuation by < 2 % and the longitudinal one by
    # < 10 %, and each doubling changes it less than the one before.
    assert abs(normal[-1] - normal[-2]) < 0.02 * normal[-1]
    assert abs(longitudinal[-1] - longitudinal[-2]) < 0.10 * longitudinal[-1]
    steps = np.abs(np.diff(longitudinal))
    assert np.all(steps[1:] < steps[:-1])


def test_contact_filter_matches_analytic_wavenumber_response():
    # Averaging a rail wave cos(k s) over the Hertz line load (1 - s^2/a^2)
    # gives 3 (sin ka - ka cos ka) / (ka)^3 (Thompson, Railway Noise and
    # Vibration, sec. 5.6). Sampled every 1 mm over a 7.2 mm half-length the
    # quadrature error is below 1e-3 in absolute terms.
    from railcorr.solvers.transient import patch_weights

    a, h = 0.0072, 1e-3
    w = patch_weights(a, h)
    half = len(w) // 2
    s = h * np.arange(-half, half + 1)
    assert w.sum() == pytest.approx(1.0, abs=1e-12)  # static loads are passed unchanged
    for lam in (0.08, 0.04, 0.02, 0.0144, 0.007):
        k = 2 * np.pi / lam
        ka = k * a
        analytic = 3 * (np.sin(ka) - ka * np.cos(ka)) / ka**3
        assert np.sum(w * np.cos(k * s)) == pytest.approx(analytic, abs=1e-3)


def test_longitudinal_residual_gives_the_static_surface_displacement(contact):
    # A slowly rolling, driven wheel pushes the railhead surface back by
    # Fx * G_xx, with G_xx = d K^-1 d^T the static flexibility of the
    # railhead-surface point (axial plus head-offset bending), computed here
    # with a direct solve of the FE system. Modes to only 1 kHz plus the
    # residual correction must reproduce it (quasi-static: 0.5 %); the plain
    # truncation misses part of it.
    beam = BeamTrack(length_m=10.0, element_m=0.05, kz_per_m2=1e8, kx_per_m2=1e7)
    f, phi = beam.modes(1000.0)
    red = reduction_from_modes(f, phi, beam.C, beam.displacement_operator, 4.5, 5.5, 1e-3, stiffness_matrix=beam.K)
    veh = vehicle_parameters(Vehicle(), 0.15)
    r = simulate(red, veh, contact, 2.0, 4.9, 0.2, 1e-5)
    d = beam.displacement_operator([5.1], "x").toarray()
    g_xx = float((d @ np.linalg.solve(beam.K, d.T))[0, 0])
    # The undamped test rail keeps a small longitudinal oscillation after the
    # start (the force on the moving point changes its modal loads), so the
    # last 0.1 m are averaged; the creep force stays at mu_t Q (0.5 %).
    last = r["x_m"] > 5.0
    fx = r["longitudinal_force_n"][last].mean()
    assert fx == pytest.approx(0.15 * veh.static_wheel_load_n, rel=5e-3)
    assert r["rail_x_m"][last].mean() == pytest.approx(-fx * g_xx, rel=5e-3)
    modal_only = float(np.sum((d @ phi) ** 2 / (2 * np.pi * f) ** 2))
    assert modal_only < 0.99 * g_xx  # the truncation alone would miss > 1 %


def test_moving_load_dynamic_amplification_matches_fryba(contact):
    # Steady state of a constant load F moving at speed V on an infinite,
    # viscously damped beam on a Winkler foundation (Fryba, Vibration of
    # solids and structures under moving loads, 1972, ch. 6): in the moving
    # frame EI w'''' + m V^2 w'' - c V w' + k w = F delta(s), so under the load
    #   w(0) = (F / pi) * integral_0^inf Re[1 / (EI q^4 - m V^2 q^2 + k + i c V q)] dq,
    # which tends to F beta / (2k) / sqrt(1 - (V/V_cr)^2) without damping.
    # A soft test beam puts V_cr = (4 k EI / m^2)^(1/4) at 79.5 m/s; a very
    # light wheel (10 kg) under a 1 t sprung mass on a soft spring is
    # practically a constant force. 10 % damping clears the start transient
    # within the run. Residual error: the finite 24 m beam and modes to
    # 400 Hz plus the static correction (0.15 % at V/V_cr = 0.5); bound 1 %.
    from scipy.integrate import quad

    from railcorr.models.vehicle import VehicleParameters

    ei, m, k = 1.0e5, 100.0, 1.0e6
    cz = 0.1 * 2 * np.sqrt(k * m)
    beam = BeamTrack(length_m=24.0, element_m=0.05, ei=ei, mass_per_m=m, kz_per_m2=k, cz_per_m2=cz,
                     kx_per_m2=1e6, cx_per_m2=1e3)
    f, phi = beam.modes(400.0)
    red = reduction_from_modes(f, phi, beam.C, beam.displacement_operator, 5.0, 19.0, 2e-3, stiffness_matrix=beam.K)
    veh = VehicleParameters(0.46, 10.0, 1.0, 1000.0, 1e4, 0.0, 0.0)
    load = veh.static_wheel_load_n
    v_cr = (4 * k * ei / m**2) ** 0.25
    speed = 0.5 * v_cr
    r = simulate(red, veh, contact, speed, 6.0, 12.0, 2e-5)

    def integrand(q):
        return (1.0 / (ei * q**4 - m * speed**2 * q**2 + k + 1j * cz * speed * q)).real

    w_ref = load / np.pi * quad(integrand, 0.0, np.inf, limit=400)[0]
    beta = (k / (4 * ei)) ** 0.25
    assert w_ref > 1.1 * load * beta / (2 * k)  # the speed effect being tested: +15 %
    tail = (r["x_m"] > 15.0) & (r["x_m"] < 18.0)
    assert np.mean(-r["rail_z_m"][tail]) == pytest.approx(w_ref, rel=0.01)


def test_bending_strain_under_a_moving_load_enters_the_creepage_at_fixed_x(contact):
    # A load moving steadily at V over a Winkler beam carries its deflection
    # w(x - V t) along, so the head surface (u = -h w') at a fixed x moves at
    # -h dw'/dt = V h w''. Under the load w'' = F / (4 beta EI) (Hetenyi), so
    # the rail surface moves *forward* under the wheel at V h F / (4 beta EI):
    # the compressed top fibre passes through the contact slower than V.
    # A free-rolling wheel (no torque) must then turn slower by the same
    # amount (omega R = V - u_dot, zero creepage), which checks that rail and
    # wheel velocities enter the creepage in one sign convention. A total
    # derivative d/dt u(X(t), t) instead of d/dt at fixed x would give 0.
    # The modes end at 20 kHz, so the curvature lacks the wavenumbers above
    # the bending wavenumber k_c of 20 kHz: the modal sum of the infinite
    # beam, w'' = (F / pi) int_0^k_c k^2 / (EI k^4 + k_f) dk, is the
    # expectation (9 % below the closed form; with modes to 5 kHz, 19 %).
    from scipy.integrate import quad

    ei, kf, h, fmax = 4.9e6, 1.0e8, 0.08, 20000.0
    # Light foundation damping (zeta ~ 1 % at the cut-on) only damps the
    # start-up ringing; its shift of the steady curvature is O(zeta V/V_cr).
    beam = BeamTrack(length_m=12.0, element_m=0.1, ei=ei, kz_per_m2=kf, cz_per_m2=2e4, cx_per_m2=2e4,
                     head_offset_m=h)
    f, phi = beam.modes(fmax)
    red = reduction_from_modes(f, phi, beam.C, beam.displacement_operator, 4.5, 7.5, 1e-3, stiffness_matrix=beam.K)
    veh = vehicle_parameters(Vehicle(), 0.0)
    r = simulate(red, veh, contact, SPEED, 4.9, 1.0, 4e-6)
    load = veh.static_wheel_load_n
    beta = (kf / (4 * ei)) ** 0.25
    mass = 54.77
    k_c = ((mass * (2 * np.pi * f.max()) ** 2 - kf) / ei) ** 0.25
    curvature = load / np.pi * quad(lambda k: k**2 / (ei * k**4 + kf), 0.0, k_c)[0]
    assert curvature < 0.93 * load / (4 * beta * ei)  # the truncation is real and sizeable
    late = r["x_m"] > 5.6  # 0.7 m after the start: the start-up has decayed
    rotation = r["rail_rotation_x_velocity_m_per_s"][late]
    # V / V_cr = 0.04 (quasi-static to (V/V_cr)^2 ~ 0.2 %), the finite mesh
    # (0.1 m cubic elements, beta le = 0.15) and the finite beam: 2 %.
    assert rotation.mean() == pytest.approx(SPEED * h * curvature, rel=0.02)
    # The neutral axis hardly moves (no traction): below 3 % of the surface.
    assert abs(r["rail_axial_x_velocity_m_per_s"][late].mean()) < 0.03 * rotation.mean()
    wheel = SPEED - r["wheel_angular_speed_rad_per_s"][late] * veh.wheel_radius_m
    assert wheel.mean() == pytest.approx(r["rail_surface_x_velocity_m_per_s"][late].mean(), rel=0.01)
    # ... so the creepage of the free-rolling wheel stays at zero (1 % of h w'').
    assert abs(r["creepage"][late].mean()) < 0.01 * h * curvature


def test_creepage_split_adds_up(discrete_track, contact, vehicle):
    # The diagnosis splits xi = wheel + rail axial + rail bending rotation +
    # rail residual; the parts are read from the same kernel quantities as the
    # creepage, so they must add up. What is left is the tolerance of the
    # implicit creep-force solve (1e-9 of mu N in force, i.e. ~4e-8 of the
    # creepage through the residual's gain, measured); bound 1e-6.
    r = simulate(discrete_track.truncated(3000.0), vehicle, contact, SPEED, 1.8, 0.1, 2e-6)
    v = SPEED
    wheel = (v - r["wheel_angular_speed_rad_per_s"] * vehicle.wheel_radius_m) / v
    surface = r["rail_surface_x_velocity_m_per_s"]
    axial = r["rail_axial_x_velocity_m_per_s"]
    rotation = r["rail_rotation_x_velocity_m_per_s"]
    parts = wheel - axial / v - rotation / v - (surface - axial - rotation) / v
    assert np.allclose(parts, r["creepage"], rtol=0, atol=1e-6 * np.abs(r["creepage"]).max())
    # The support at the foot couples compression and bending: both parts move.
    assert np.abs(axial).max() > 0 and np.abs(rotation).max() > 0


def test_longitudinal_residual_is_read_at_fixed_x(contact, vehicle):
    # The quasi-static rail surface displacement of a tangential load -Fx at
    # X(t) is u(x, t) = -R(x, X) Fx with R the static flexibility. The rail
    # material point under the wheel moves at d/dt u at fixed x = X:
    # -R(X, X) dFx/dt - V Fx dR(x, X)/dX|x=X, not the total derivative along
    # the contact (which adds V du/dx and doubles the second term). A rod on
    # discrete springs with *no* axial mode kept puts all of it in the
    # residual; R and its partial derivative are computed here from K^-1 with
    # the same contact-filter weights, independently of the solver's tables.
    from railcorr.solvers.transient import patch_weights

    a0, step = 0.0072, 1e-3
    # head and foot on the neutral axis: axial motion uncoupled from bending
    beam = BeamTrack(length_m=6.0, element_m=0.05, kz_per_m2=1e6, kx_per_m2=1e3, support_spacing_m=0.6,
                     head_offset_m=0.0, foot_offset_m=0.0)
    f, phi = beam.modes(3000.0)
    red = reduction_from_modes(f, phi, beam.C, beam.displacement_operator, 1.5, 4.5, step,
                               patch_half_length_m=a0, stiffness_matrix=beam.K)
    axial = np.abs(red.shapes_x).max(axis=0) > 1e-9 * np.abs(red.shapes_x).max()
    red = red.subset(~axial)
    r = simulate(red, vehicle, contact, SPEED, 1.8, 0.9, 2e-6)
    kinv = np.linalg.inv(beam.K)
    w = patch_weights(a0, step)
    s = step * (np.arange(len(w)) - len(w) // 2)

    def op(x):
        return sum(wj * beam.displacement_operator([x + sj], "x").toarray()[0] for wj, sj in zip(w, s))

    fx, x = r["longitudinal_force_n"], r["x_m"]
    picks = np.linspace(2000, len(x) - 1, 40).astype(int)
    h = 1e-4
    expected, old_frame = [], []
    for n in picks:
        d = op(x[n])
        flex = d @ kinv @ d
        partial = (d @ kinv @ op(x[n] + h) - d @ kinv @ op(x[n] - h)) / (2 * h)
        rate = (fx[n] - fx[n - 1]) / 2e-6  # the kernel's backward difference
        expected.append(-flex * rate - SPEED * fx[n] * partial)
        old_frame.append(-flex * rate - 2 * SPEED * fx[n] * partial)
    got = r["rail_surface_x_velocity_m_per_s"][picks]
    expected, old_frame = np.array(expected), np.array(old_frame)
    rms = lambda a: np.sqrt(np.mean(a**2))  # noqa: E731
    # Measured 4 %: the solver interpolates the tabulated R(X, X) linearly on
    # the 1 mm grid, so its slope is constant per cell while the exact one
    # turns over the 7 mm patch near each support. Bound 10 %; the total
    # derivative would be off by ~120 %.
    assert rms(got - expected) < 0.1 * rms(expected)
    assert rms(old_frame - expected) > 0.5 * rms(expected)


def test_start_from_the_moving_state_has_no_creep_jump(contact):
    # On a uniform Winkler beam a load moving at constant V has an exact
    # steady state, so a run that starts in it must keep the set traction from
    # the first step. Starting the rail at rest (modal velocities 0) instead
    # leaves the steady surface velocity V h w'' (here 2e-4 of creepage, 15 %
    # of the steady 1.4e-3) to build up after the start: the creep force then
    # jumped by ~10 % (measured) and took centimetres of rolling to recover.
    # Now 1.4 % (the part of the beam's response that is not quasi-static at
    # V / V_cr = 0.04 and the fast modes' ringing); bound 4 %.
    ei, kf = 4.9e6, 1.0e8
    beam = BeamTrack(length_m=12.0, element_m=0.1, ei=ei, kz_per_m2=kf, cz_per_m2=2e4, cx_per_m2=2e4)
    f, phi = beam.modes(20000.0)
    red = reduction_from_modes(f, phi, beam.C, beam.displacement_operator, 4.5, 7.5, 1e-3, stiffness_matrix=beam.K)
    veh = vehicle_parameters(Vehicle(), 0.15)
    r = simulate(red, veh, contact, SPEED, 4.9, 0.3, 4e-6)
    target = 0.15 * veh.static_wheel_load_n
    assert np.abs(r["longitudinal_force_n"] / target - 1.0).max() < 0.04


def test_cross_residual_restores_the_bending_strain_of_truncated_modes(contact):
    # The surface strain h w'' under a moving wheel is carried by short bending
    # waves, so a modal sum to 2 kHz misses ~30 % of it (see the test above
    # for the law). The cross residual R_xz (vertical force -> surface
    # longitudinal motion of the truncated modes) puts it back: the rail
    # surface velocity at the contact must be V h F / (4 beta EI) (Hetenyi)
    # whatever the truncation. What is left is the FE mesh: cubic elements
    # of 0.05 m give the point-load curvature 2 % low (1 % at 0.025 m, 4 % at
    # 0.1 m, measured: first order in the element length); bound 3 %.
    ei, kf, h = 4.9e6, 1.0e8, 0.08
    beam = BeamTrack(length_m=12.0, element_m=0.05, ei=ei, kz_per_m2=kf, cz_per_m2=2e4, cx_per_m2=2e4,
                     head_offset_m=h)
    f, phi = beam.modes(2000.0)
    veh = vehicle_parameters(Vehicle(), 0.0)
    load = veh.static_wheel_load_n
    closed_form = SPEED * h * load / (4 * (kf / (4 * ei)) ** 0.25 * ei)
    means = []
    for stiffness in (beam.K, None):
        red = reduction_from_modes(f, phi, beam.C, beam.displacement_operator, 4.5, 7.5, 1e-3, stiffness_matrix=stiffness)
        r = simulate(red, veh, contact, SPEED, 4.9, 1.0, 4e-6)
        late = r["x_m"] > 5.6
        means.append(r["rail_surface_x_velocity_m_per_s"][late].mean())
    assert means[0] == pytest.approx(closed_form, rel=0.03)
    assert means[1] < 0.8 * closed_form  # without the residual: the truncation shows
