"""Hertz, Kalker coefficients and FASTSIM against textbook values."""

import math

import numpy as np
import pytest

from railcorr.contact import fastsim, hertz_contact, kalker_coefficients, wheel_rail_hertz
from railcorr.contact.hertz import contact_modulus_pa, eccentricity_squared

E_STEEL = 210e9
NU_STEEL = 0.3
G_STEEL = E_STEEL / (2 * (1 + NU_STEEL))


def test_sphere_on_flat_matches_johnson():
    # Johnson, Contact Mechanics, eq. 4.22-4.23: a = (3 P R / 4 E*)^(1/3), delta = a^2 / R.
    radius = 0.02
    load = 500.0
    e_star = contact_modulus_pa(E_STEEL, NU_STEEL)
    h = hertz_contact(1.0 / radius, 1.0 / radius, e_star)
    a_ref = (3 * load * radius / (4 * e_star)) ** (1 / 3)
    a, b = h.semi_axes_m(load)
    # The closed form is exact; only floating point separates them.
    assert a == pytest.approx(a_ref, rel=1e-9)
    assert b == pytest.approx(a_ref, rel=1e-9)
    assert h.approach_m(load) == pytest.approx(a_ref**2 / radius, rel=1e-9)
    assert h.peak_pressure_pa(load) == pytest.approx(3 * load / (2 * math.pi * a_ref**2), rel=1e-9)


def test_nearly_circular_ellipse_tends_to_sphere():
    # A curvature ratio of 1 + 1e-6 must give the axisymmetric result to ~1e-6
    # (the elliptic relations are continuous at e = 0).
    e_star = contact_modulus_pa(E_STEEL, NU_STEEL)
    load = 1e4
    h0 = hertz_contact(10.0, 10.0, e_star)
    h1 = hertz_contact(10.0, 10.0 * (1 + 1e-6), e_star)
    assert h1.approach_m(load) == pytest.approx(h0.approach_m(load), rel=1e-5)
    assert h1.semi_axes_m(load)[0] == pytest.approx(h0.semi_axes_m(load)[0], rel=1e-5)


def test_elliptic_relations_are_satisfied():
    # Back-substitute into Johnson's relations (section 3.6):
    #   A = p0 b/(E* a^2 e^2)(K-E),  B = p0 b/(E* a^2 e^2)((a/b)^2 E - K),  delta = p0 b K / E*.
    from scipy.special import ellipe, ellipk

    e_star = contact_modulus_pa(E_STEEL, NU_STEEL)
    load = 1.0e5
    h = wheel_rail_hertz(0.46, 0.30, E_STEEL, NU_STEEL)
    a, b = h.semi_axes_m(load)
    assert a > b  # the major axis lies along the flatter direction (wheel radius 0.46 > crown 0.30)
    m = 1 - (b / a) ** 2
    k, e = ellipk(m), ellipe(m)
    p0 = 3 * load / (2 * math.pi * a * b)
    big_a = p0 * b / (e_star * a**2 * m) * (k - e)
    big_b = p0 * b / (e_star * a**2 * m) * ((a / b) ** 2 * e - k)
    assert big_a == pytest.approx(1 / (2 * 0.46), rel=1e-8)
    assert big_b == pytest.approx(1 / (2 * 0.30), rel=1e-8)
    assert h.approach_m(load) == pytest.approx(p0 * b * k / e_star, rel=1e-8)
    # The 1.5 power law: doubling the approach multiplies the force by 2^1.5.
    d = h.approach_m(load)
    assert h.force_n(2 * d) == pytest.approx(load * 2**1.5, rel=1e-10)
    assert h.force_n(-1e-6) == 0.0  # loss of contact


def test_ellipse_ratio_against_greenwood_approximation():
    # Greenwood's approximation b/a ~ (A/B)^(2/3) is within about 3 % for
    # curvature ratios up to ~10 (Johnson 1985, p. 98); a looser 5 % bound.
    for ratio in (1.5, 3.0, 10.0):
        m = eccentricity_squared(ratio)
        assert math.sqrt(1 - m) == pytest.approx(ratio ** (-2 / 3), rel=0.05)


def test_kalker_table_limits():
    # Kalker's analytic thin-strip limit (a/b -> 0): C11 = pi^2 / (4 (1 - nu)),
    # C22 = pi^2 / 4. At a/b = 0.1 the table is within 2 % of it.
    for nu in (0.0, 0.25, 0.5):
        c11, c22, _ = kalker_coefficients(0.1, nu)
        assert c11 == pytest.approx(math.pi**2 / (4 * (1 - nu)), rel=0.02)
        assert c22 == pytest.approx(math.pi**2 / 4, rel=0.03)
    # At nu = 0 the longitudinal and lateral coefficients coincide (isotropy).
    for ratio in (0.3, 1.0, 2.5):
        c11, c22, _ = kalker_coefficients(ratio, 0.0)
        assert c11 == pytest.approx(c22, rel=1e-12)
    # Tabulated node: a/b = 1, nu = 0.25 -> 4.12, 3.67, 1.47.
    assert kalker_coefficients(1.0, 0.25) == pytest.approx((4.12, 3.67, 1.47), rel=1e-12)


@pytest.fixture(scope="module")
def patch():
    h = wheel_rail_hertz(0.46)
    load = 1.0e5
    a, b = h.semi_axes_m(load)
    return a, b, load


def test_fastsim_linear_range_matches_kalker(patch):
    # At very small creepage the whole patch adheres and FASTSIM reproduces the
    # linear theory (its flexibility is built from C11); the midpoint rule on a
    # 40 x 40 grid is exact for the linear traction along x and its error
    # across y is O(1/ny^2) ~ 1e-3, so 0.5 % is a safe bound.
    a, b, load = patch
    c11, c22, _ = kalker_coefficients(a / b, NU_STEEL)
    xi = 1e-6
    r = fastsim(a, b, load, xi, shear_modulus_pa=G_STEEL)
    assert r.fx_n == pytest.approx(-G_STEEL * a * b * c11 * xi, rel=5e-3)
    assert abs(r.fy_n) < 1e-9 * abs(r.fx_n)
    eta = 1e-6
    r = fastsim(a, b, load, 0.0, eta, shear_modulus_pa=G_STEEL)
    assert r.fy_n == pytest.approx(-G_STEEL * a * b * c22 * eta, rel=5e-3)


def test_fastsim_saturates_at_mu_n(patch):
    a, b, load = patch
    mu = 0.4
    for xi in (0.05, -0.2):
        r = fastsim(a, b, load, xi, friction_coefficient=mu, shear_modulus_pa=G_STEEL)
        # Full sliding: every cell at the traction bound; the pressure is
        # normalised on the grid, so the sum is mu N to rounding.
        assert abs(r.fx_n) == pytest.approx(mu * load, rel=1e-9)
        assert np.sign(r.fx_n) == -np.sign(xi)  # the force opposes the wheel's slip
        assert r.slip_zone.all()
        # Frictional power approaches |F| |xi| V when the bristle storage is negligible.
        assert r.frictional_power_w == pytest.approx(mu * load * abs(xi), rel=0.05)


def test_fastsim_traction_curve_is_monotone_and_bounded(patch):
    a, b, load = patch
    forces = [abs(fastsim(a, b, load, xi, shear_modulus_pa=G_STEEL).fx_n) for xi in np.geomspace(1e-5, 1e-1, 12)]
    assert np.all(np.diff(forces) >= -1e-9)
    assert max(forces) <= 0.4 * load * (1 + 1e-12)
    # Slip power is non-negative in every cell (friction dissipates).
    r = fastsim(a, b, load, 2e-3, shear_modulus_pa=G_STEEL)
    local = -(r.px_pa * r.sx_m_per_s + r.py_pa * r.sy_m_per_s)
    assert local.min() >= 0.0


def test_fastsim_spin_linear_range_matches_kalker(patch):
    # Pure spin at small magnitude: Kalker's linear theory Fy = -G c^3 C23 phi
    # with c = sqrt(a b); FASTSIM uses L3 = pi a sqrt(a/b) / (4 G C23), which
    # reproduces it exactly in full adhesion (grid error O(1/n^2), 1 % bound),
    # and no longitudinal force by symmetry.
    a, b, load = patch
    _, _, c23 = kalker_coefficients(a / b, NU_STEEL)
    phi = 1e-4  # 1/m; c phi = 6e-7, deep in the linear range
    r = fastsim(a, b, load, 0.0, 0.0, phi, shear_modulus_pa=G_STEEL)
    c = math.sqrt(a * b)
    assert r.fy_n == pytest.approx(-G_STEEL * c**3 * c23 * phi, rel=0.01)
    assert abs(r.fx_n) < 1e-6 * abs(r.fy_n)
