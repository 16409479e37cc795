"""SAFE dispersion of the free 54E1 rail (railcorr.post.safe) against the rod and the beam.

At long wavelengths the section moves rigidly: the longitudinal branch is
the rod's omega = c k (c = sqrt(E / rho); the Rayleigh-Love correction
(nu k r_p)^2 / 2 is 1e-4 here) and the vertical bending branch is Euler-
Bernoulli's omega = k^2 sqrt(E I / rho A) (Timoshenko's correction is of
order (k r)^2 = 1e-3 at k = 0.5 rad/m). I and A of the polygon
(railcorr.fe.sections.profile_properties); the quad mesh covers the
polygon exactly.
"""

from __future__ import annotations

import numpy as np
import pytest

from railcorr.fe.sections import profile_properties
from railcorr.models.solid_chain import section_mesh
from railcorr.models.solid_track import ROW_Y_M
from railcorr.post.safe import safe_dispersion

E_PA, NU, RHO = 210e9, 0.3, 7850.0


@pytest.fixture(scope="module")
def half_section():
    return section_mesh("54E1", True, 0.01, ROW_Y_M)


def test_long_waves_are_rod_and_beam(half_section):
    props = profile_properties("54E1", NU)
    k = np.array([0.5, 1.0])
    disp = safe_dispersion(half_section, k, E_PA, NU, RHO, branches=4, half=True)
    lon = np.array([b[0] for b in disp.branch(0)])
    vert = np.array([b[0] for b in disp.branch(2)])
    rod = k * np.sqrt(E_PA / RHO) / (2 * np.pi)
    # Timoshenko's lower branch (Graff, Wave Motion in Elastic Solids, 3.4):
    # rho^2 I / (kappa G) w^4 - (rho A + rho I k^2 (1 + E / (kappa G))) w^2 + E I k^4 = 0,
    # kappa A the polygon's vertical shear area.
    A, I, ks = props.area_m2, props.second_moment_y_m4, props.shear_area_z_m2
    G = E_PA / (2 * (1 + NU))
    a = RHO**2 * I / (ks / A * G)
    b = -(RHO * A + RHO * I * k**2 * (1 + E_PA / (ks / A * G)))
    c = E_PA * I * k**4
    w2 = (-b - np.sqrt(b * b - 4 * a * c)) / (2 * a)
    timoshenko = np.sqrt(w2) / (2 * np.pi)
    euler = k**2 * np.sqrt(E_PA * I / (RHO * A)) / (2 * np.pi)
    # Rod: 0.1 % (Rayleigh-Love 1e-4, round-off of the eigensolver far below).
    assert np.allclose(lon, rod, rtol=1e-3), (lon, rod)
    # Timoshenko: 0.3 % (the beam's shear coefficient is itself an
    # approximation of the section's shear warping; bilinear quads).
    assert np.allclose(vert, timoshenko, rtol=3e-3), (vert, timoshenko)
    # and below Euler-Bernoulli (shear and rotary inertia soften the wave).
    assert np.all(vert < euler)


def test_full_section_has_lateral_and_torsion_branches(half_section):
    full = section_mesh("54E1", False, 0.01, ROW_Y_M)
    disp_full = safe_dispersion(full, [2.0], E_PA, NU, RHO, branches=4)
    disp_half = safe_dispersion(half_section, [2.0], E_PA, NU, RHO, branches=2, half=True)
    # The half section's (symmetric) branches are among the full section's.
    for f in disp_half.frequency_hz[0]:
        assert np.min(np.abs(disp_full.frequency_hz[0] - f)) < 1e-3 * f
    # ... and the full section adds waves dominated by lateral motion
    # (lateral bending; torsion moves the head and foot sideways).
    assert np.any(disp_full.energy_xyz[0, :, 1] > 0.5)
