"""Non-steady FASTSIM (railcorr.contact.fastsim_transient) and the paper's start of the transient.

References: steady FASTSIM (Kalker 1982) on a fine grid for the constant-creepage limit; the
closed-form solution of Kalker's linear non-steady simplified theory (derived below) for the
build-up after a creepage step and for the harmonic response against omega a / V.
"""

import sys
from pathlib import Path

import numpy as np
import pytest

sys.path.insert(0, str(Path(__file__).parent))
from _vt_beam_track import BeamTrack  # noqa: E402

from railcorr.contact import wheel_rail_hertz  # noqa: E402
from railcorr.contact.fastsim import fastsim  # noqa: E402
from railcorr.contact.fastsim_transient import TransientPatch  # noqa: E402
from railcorr.contact.kalker import kalker_coefficients  # noqa: E402
from railcorr.models.vehicle import vehicle_parameters  # noqa: E402
from railcorr.schema import Vehicle  # noqa: E402
from railcorr.solvers.transient import ContactParameters, WearGrid, reduction_from_modes, rigid_track, simulate  # noqa: E402

E, NU = 210e9, 0.3
G = E / (2 * (1 + NU))
SPEED = 140 / 3.6
A, B, N = 6.5e-3, 5.0e-3, 1.0e5  # a wheel-rail patch under 100 kN
MU = 0.4
C11, C22, C23 = kalker_coefficients(A / B, NU)


def _roll(xi_of_t, distance_m, dt=2e-6, eta=0.0, phi=0.0, dmat=0.25e-3):
    """Roll a patch of fixed size over a rigid rail; returns time, Fx, Fy, frictional power histories."""
    p = TransientPatch(16, dmat, 0.0, 2 * A)
    x, t = 0.05, 0.0
    rows = []
    for _ in range(int(distance_m / (SPEED * dt))):
        t += dt
        x += SPEED * dt
        fx, fy, pw = p.step(x, SPEED * dt, dt, A, B, N, MU, xi_of_t(t - 0.5 * dt), eta, phi, G, C11, C22, C23)
        rows.append((t, fx, fy, pw))
    return np.array(rows).T


def _strip_integral(fun):
    """Integral over the elliptical patch of fun(h) dy, h = a sqrt(1 - y^2/b^2) the strip half-length."""
    y = np.linspace(-B, B, 20001)
    h = A * np.sqrt(np.clip(1 - (y / B) ** 2, 0, None))
    return np.trapezoid(fun(h), y)


@pytest.mark.parametrize("xi, phi", [(5e-4, 0.0), (1.5e-3, 0.054), (5e-3, 0.0)])
def test_constant_creepage_gives_steady_fastsim(xi, phi):
    # Once the patch has been renewed (rolled > 2a) with constant creepage the
    # state is the steady one: forces within 1 % of steady FASTSIM on a fine
    # (200 x 100) grid (measured 0.03-0.17 %: the points sample the pressure
    # at 0.25 mm).
    t, fx, fy, pw = _roll(lambda _t: xi, 0.04, phi=phi)
    ref = fastsim(A, B, N, xi, 0.0, phi, MU, G, NU, SPEED, 200, 100)
    assert fx[-100:].mean() == pytest.approx(ref.fx_n, rel=0.01)
    if phi:
        assert fy[-100:].mean() == pytest.approx(ref.fy_n, rel=0.01)
    else:
        # frictional-work identity of the simplified theory in steady rolling:
        # sum tau s dA = -Fx xi V (1 %; measured < 0.1 %)
        assert pw[-100:].mean() == pytest.approx(-fx[-100:].mean() * xi * SPEED, rel=0.01)


def test_force_builds_up_over_a_patch_length_after_a_creepage_step():
    # Linear theory (adhesion; xi = 1e-5 keeps the slip zone to a sliver at the
    # trailing edge): after rolling a distance d from the step, a point that
    # entered s from the leading edge carries u = -xi min(s, d), so a strip of
    # half-length h gives F ~ 2 h d - d^2 / 2 (d < 2h), the steady (2h)^2 / 2
    # beyond. Bound 2 % of the steady force (the discrete points, the sliver).
    xi = 1e-5
    t, fx, _, _ = _roll(lambda tt: xi, 0.03)
    d = SPEED * t
    steady = _strip_integral(lambda h: (2 * h) ** 2 / 2)
    for frac in (0.25, 0.5, 1.0, 1.5, 2.0):
        dd = frac * A
        expected = _strip_integral(lambda h: np.where(dd < 2 * h, 2 * h * dd - dd**2 / 2, (2 * h) ** 2 / 2)) / steady
        got = fx[np.searchsorted(d, dd)] / fx[-1]
        assert got == pytest.approx(expected, abs=0.02)
    # "about a patch length": half the force after rolling a / 2 ... a, all of it after 2 a
    assert fx[np.searchsorted(d, 0.5 * A)] / fx[-1] < 0.5
    assert fx[np.searchsorted(d, 2.0 * A)] / fx[-1] > 0.99


def _analytic_transfer(k_per_m):
    # Linear non-steady simplified theory, full adhesion, xi(t) = xi1 exp(i omega t):
    # L (du/dt - V du/dx) = ... gives U' - i k U = xi with U(h) = 0 at the leading
    # edge, k = omega / V, so U(s) = (i xi / k)(1 - exp(-i k s)) with s = h - x.
    # Its integral over the strip is (i xi / k)(2h - (1 - exp(-2ikh))/(ik)); the
    # transfer is that over the steady -xi (2h)^2 / 2.
    k = k_per_m
    num = _strip_integral(lambda h: (1j / k) * (2 * h - (1 - np.exp(-2j * k * h)) / (1j * k)))
    den = _strip_integral(lambda h: -(2 * h) ** 2 / 2)
    return num / den


@pytest.mark.parametrize("omega_a_over_v", [0.25, 1.0, 2.0])
def test_harmonic_creepage_response_matches_the_linear_nonsteady_theory(omega_a_over_v):
    # Reference: the closed-form harmonic response of Kalker's linear
    # non-steady simplified theory (above). Its features are those of the
    # exact non-steady theory's frequency-dependent creep coefficients
    # (Knothe & Gross-Thebing, VSD 15, 1986): the force lags the creepage and
    # its amplitude falls as omega a / V grows past ~1. Bounds: amplitude 1.5 %,
    # phase 1.5 degrees (measured 0.4 % and 0.2 degrees with 0.25 mm points
    # and dt = 1 us; the 1e-5 creepage leaves a slip sliver of ~0.3 %).
    xi1 = 1e-5
    omega = omega_a_over_v * SPEED / A
    period = 2 * np.pi / omega
    run = SPEED * (3 * A / SPEED + 5 * period)
    t, fx, _, _ = _roll(lambda tt: xi1 * np.sin(omega * tt), run, dt=1e-6)
    keep = t > t[-1] - 3 * period
    basis = np.column_stack([np.sin(omega * t[keep]), np.cos(omega * t[keep])])
    cs, cc = np.linalg.lstsq(basis, fx[keep], rcond=None)[0]
    f_steady = _roll(lambda tt: xi1, 3 * A, dt=1e-6)[1][-1]
    got = (cs + 1j * cc) / f_steady
    ref = _analytic_transfer(omega / SPEED)
    assert abs(got) == pytest.approx(abs(ref), rel=0.015)
    assert np.degrees(np.angle(got)) == pytest.approx(np.degrees(np.angle(ref)), abs=1.5)


@pytest.fixture(scope="module")
def contact():
    return ContactParameters(wheel_rail_hertz(0.46), 0.4, G, NU)


def test_rigid_rail_transient_contact_wear_and_work(contact):
    # Moving start on a rigid rail: the patch state is pre-rolled to the steady
    # one, so the forces stay at Q and 0.15 Q (0.3 %: the points' sampling of
    # the steady state, above), and the frictional work deposited on the wear
    # grid (paper Eq. 1) sums to the kernel's frictional work (3 %: the
    # trapezoidal y quadrature over 41 rows of a density vanishing at |y| = b).
    vehicle = vehicle_parameters(Vehicle(), 0.15)
    load = vehicle.static_wheel_load_n
    b = contact.hertz.semi_axes_m(load)[1]
    grid = WearGrid(0.0, 0.5e-3, 801, np.linspace(-b, b, 41))
    r = simulate(rigid_track(0.0, 0.5), vehicle, contact, SPEED, 0.0, 0.3, 2e-6, wear_grid=grid,
                 tangential_contact="fastsim-transient")
    assert np.allclose(r["normal_force_n"], load, rtol=1e-12)
    assert np.allclose(r["longitudinal_force_n"], 0.15 * load, rtol=3e-3)
    w = r.frictional_work_j_per_m2
    x = r.wear_grid.x_m
    inner = (x > 0.02) & (x < 0.28)
    centre = w[len(grid.y_m) // 2, inner]
    assert centre.std() / centre.mean() < 5e-3  # uniform in steady rolling
    power = (r["frictional_work_j"][-1] - r["frictional_work_j"][0]) / (r["time_s"][-1] - r["time_s"][0])
    per_metre = np.trapezoid(w[:, inner].mean(axis=1), dx=grid.y_m[1] - grid.y_m[0])
    assert per_metre == pytest.approx(power / SPEED, rel=0.03)


@pytest.fixture(scope="module")
def beam_track():
    beam = BeamTrack(length_m=6.0, element_m=0.02, kz_per_m2=1e6, kx_per_m2=1e3, support_spacing_m=0.6)
    f, phi = beam.modes(4000.0)
    red = reduction_from_modes(f, phi, beam.C, beam.displacement_operator, 1.5, 4.5, 1e-3,
                               patch_half_length_m=0.0072, stiffness_matrix=beam.K)
    return beam, red


def test_paper_start_first_step_is_the_static_solution(beam_track, contact):
    # Paper 2.1.1: the run starts from static equilibrium under the wheel load
    # with the rail at rest. The first step must then be that solution: the
    # normal force is the static load, the rail top under the wheel sits at
    # the static deflection of a direct sparse solve of the full (unreduced)
    # model under the same patch-filtered load (modes + residual correction
    # are exact in statics: 1e-6), no creep force yet, the wheel turning at V/R.
    beam, red = beam_track
    vehicle = vehicle_parameters(Vehicle(), 0.15)
    load = vehicle.static_wheel_load_n
    r = simulate(red, vehicle, contact, SPEED, 1.8, 0.002, 2e-6, start="paper", tangential_contact="fastsim-transient")
    import scipy.sparse as sp
    from scipy.sparse.linalg import spsolve

    from railcorr.solvers.transient import patch_weights

    step = 1e-3
    w = patch_weights(0.0072, step)
    xs = 1.8 + step * (np.arange(len(w)) - len(w) // 2)
    d = sp.csr_matrix(w @ beam.displacement_operator(xs, "z").toarray())
    static = float((d @ spsolve(sp.csc_matrix(beam.K), -load * d.toarray().ravel()))[0])
    assert r["normal_force_n"][0] == pytest.approx(load, rel=1e-9)
    assert r["rail_z_m"][0] == pytest.approx(static, rel=1e-6)
    assert abs(r["longitudinal_force_n"][0]) < 1e-3 * load
    assert r["wheel_angular_speed_rad_per_s"][0] == pytest.approx(SPEED / vehicle.wheel_radius_m, rel=1e-12)
    # at rest means at rest: the rail's modal velocities start at zero, so the
    # modal railhead surface velocity under the wheel (axial + bending
    # rotation parts) is exactly zero in step one; the moving start has the
    # moving-load velocity V h w'' there instead
    modal = r["rail_axial_x_velocity_m_per_s"][0] + r["rail_rotation_x_velocity_m_per_s"][0]
    assert modal == 0.0
    moving = simulate(red, vehicle, contact, SPEED, 1.8, 0.002, 2e-6, start="moving")
    assert abs(moving["rail_axial_x_velocity_m_per_s"][0] + moving["rail_rotation_x_velocity_m_per_s"][0]) > 1e-4


def test_energy_balance_with_the_transient_contact_and_the_paper_start(beam_track, contact):
    # Work in = stored change + dissipated with the non-steady contact (its
    # absorbed power -Fx xi V is the dissipated term: the friction plus the
    # change of the elastic energy the patch holds). The paper start launches
    # the rail from rest, so the vibration energy is larger than from the
    # moving state; symplectic Euler's modified-energy offset is O(omega dt)
    # of it (see test_vt_transient.test_energy_balance): 3e-3 bound.
    _, red = beam_track
    vehicle = vehicle_parameters(Vehicle(), 0.15)
    r = simulate(red, vehicle, contact, SPEED, 1.8, 0.4, 2e-6, start="paper", tangential_contact="fastsim-transient")
    eb = r.energy_balance()
    residual = eb["work_in_j"] - eb["stored_change_j"] - eb["dissipated_j"]
    scale = np.abs(eb["dissipated_j"][-1]) + np.abs(eb["stored_change_j"]).max()
    assert np.abs(residual).max() < 3e-3 * scale
    # the friction is the contact's absorbed work up to what the patch still holds (5 %)
    assert r["frictional_work_j"][-1] == pytest.approx(r["contact_dissipation_j"][-1], rel=0.05)
    # the torque step: the creep force rises from 0 to the set traction
    fx = r["longitudinal_force_n"]
    assert abs(fx[0]) < 0.01 * fx[-1]
    assert fx[-2000:].mean() == pytest.approx(0.15 * vehicle.static_wheel_load_n, rel=0.1)


def test_time_step_convergence_with_the_transient_contact(beam_track, contact):
    # The non-steady contact holds its flexibility at the operating point's
    # value: a flexibility following the instantaneous creepage ratio made
    # the step's force jump (step-to-step chatter of ~1 kN whose band RMS
    # depended on dt by tens of per cent). Here the band-passed Fx RMS of a
    # paper-start run converges like the steady contact's (first order):
    # 2 us within 0.5 % of 1 us, and once the torque step's rise is over
    # (after 0.15 m) the force changes smoothly from step to step (below 20 N
    # per 2 us step; the chatter was ~1000 N).
    from railcorr.post.corrugation import bandpass, resample_uniform

    _, red = beam_track
    vehicle = vehicle_parameters(Vehicle(), 0.15)
    rms = []
    for dt in (2e-6, 1e-6):
        r = simulate(red, vehicle, contact, SPEED, 1.8, 0.3, dt, start="paper", tangential_contact="fastsim-transient")
        x = r["x_m"] - 1.8
        xs, fx = resample_uniform(x, r["longitudinal_force_n"], 0.5e-3, 0.0, 0.28)
        bp = bandpass(fx, 0.5e-3)[xs >= 0.1]
        rms.append(float(np.sqrt(np.mean(bp**2))))
        if dt == 2e-6:
            assert np.abs(np.diff(r["longitudinal_force_n"][x > 0.15])).max() < 20.0
    assert rms[0] == pytest.approx(rms[1], rel=5e-3)


def test_torque_ramp(beam_track, contact):
    # torque_ramp_s: the driving torque rises linearly from 0 at t = 0. The
    # torque work booked by the kernel is then sum T(t) omega dt with T(t) =
    # T t / ramp (checked against the recorded spin to 1e-9: the same sum),
    # and the creep force lags the step's.
    _, red = beam_track
    vehicle = vehicle_parameters(Vehicle(), 0.15)
    ramp = 1e-3
    dt = 2e-6
    r = simulate(red, vehicle, contact, SPEED, 1.8, 0.06, dt, start="paper", tangential_contact="fastsim-transient",
                 torque_ramp_s=ramp)
    step = simulate(red, vehicle, contact, SPEED, 1.8, 0.06, dt, start="paper", tangential_contact="fastsim-transient")
    t = r["time_s"]
    torque = vehicle.driving_torque_n_m * np.minimum(t / ramp, 1.0)
    expected = np.cumsum(torque * r["wheel_angular_speed_rad_per_s"] * dt)
    assert r["torque_work_j"][-1] == pytest.approx(expected[-1], rel=1e-9)
    early = t < 0.5e-3
    assert r["longitudinal_force_n"][early].mean() < 0.5 * step["longitudinal_force_n"][early].mean()
