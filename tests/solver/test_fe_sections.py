"""Section properties from polygons (sectionproperties) against textbook formulas and EN 13674-1."""

from __future__ import annotations

import numpy as np
import pytest

from railcorr.fe.sections import (
    IPE200,
    i_beam_section,
    i_section_polygon,
    load_profile,
    polygon_properties,
    profile_properties,
    rail_54e1_section,
    rig_rail_section,
)


def rect(b, h):
    return [(0, 0), (b, 0), (b, h), (0, h)]


def test_rectangle_area_second_moments_and_torsion_series():
    b, h = 0.10, 0.02
    p = polygon_properties(rect(b, h), poisson_ratio=0.0)
    # Geometric integrals of a polygon are exact: only round-off.
    assert p.area_m2 == pytest.approx(b * h, rel=1e-12)
    assert p.second_moment_y_m4 == pytest.approx(b * h**3 / 12, rel=1e-10)
    assert p.second_moment_z_m4 == pytest.approx(h * b**3 / 12, rel=1e-10)
    assert p.centroid_z_m == pytest.approx(h / 2, rel=1e-12)
    # Saint-Venant J of a rectangle (Timoshenko & Goodier, Theory of
    # Elasticity, sec. 109): J = a t^3/3 [1 - 192 t/(pi^5 a) sum tanh(n pi a/2t)/n^5].
    n = np.arange(1, 40, 2)
    j = b * h**3 / 3 * (1 - 192 / np.pi**5 * h / b * np.sum(np.tanh(n * np.pi * b / (2 * h)) / n**5))
    # The warping function is solved with quadratic triangles on a few hundred
    # elements: the FE J converges from above at O(h^4) and is within 0.2 %
    # here (measured 0.003 %); 0.5 % leaves margin for mesher changes.
    assert p.torsion_constant_m4 == pytest.approx(j, rel=5e-3)
    # With nu = 0 the shear coefficient of a rectangle is 5/6 in both
    # directions (the elasticity solution of Cowper 1966 / Pilkey 2002 for nu = 0).
    assert p.shear_area_y_m2 / p.area_m2 == pytest.approx(5 / 6, rel=5e-3)
    assert p.shear_area_z_m2 / p.area_m2 == pytest.approx(5 / 6, rel=2e-2)


def test_circle_polar_torsion_constant():
    r = 0.03
    t = np.linspace(0, 2 * np.pi, 257)[:-1]
    p = polygon_properties(np.column_stack([r * np.cos(t), r * np.sin(t)]), poisson_ratio=0.3)
    # A 256-gon has area (256/2pi) sin(2pi/256) pi r^2 = 0.99990 pi r^2 and J
    # about 0.9998 of the circle's; the warping FE adds < 0.1 %: 0.5 %.
    assert p.torsion_constant_m4 == pytest.approx(np.pi * r**4 / 2, rel=5e-3)
    assert p.second_moment_y_m4 == pytest.approx(np.pi * r**4 / 4, rel=5e-3)
    # Shear coefficient of a solid circle for nu = 0: 6/7 (Cowper 1966,
    # 6 (1 + nu) / (7 + 6 nu); the definitions in the literature differ for
    # nu > 0, they all agree at nu = 0). Measured 0.857147 vs 0.857143.
    p0 = polygon_properties(np.column_stack([r * np.cos(t), r * np.sin(t)]), poisson_ratio=0.0)
    assert p0.shear_area_z_m2 / p0.area_m2 == pytest.approx(6 / 7, rel=2e-3)


def test_i_section_against_textbook_formulas():
    h, b, tw, tf = IPE200["depth_m"], IPE200["width_m"], IPE200["web_m"], IPE200["flange_m"]
    p = polygon_properties(i_section_polygon(h, b, tw, tf), poisson_ratio=0.3)
    area = 2 * b * tf + (h - 2 * tf) * tw
    iy = (b * h**3 - (b - tw) * (h - 2 * tf) ** 3) / 12
    iz = 2 * tf * b**3 / 12 + (h - 2 * tf) * tw**3 / 12
    assert p.area_m2 == pytest.approx(area, rel=1e-10)
    assert p.second_moment_y_m4 == pytest.approx(iy, rel=1e-10)
    assert p.second_moment_z_m4 == pytest.approx(iz, rel=1e-10)
    # Thin-walled open section J = sum b t^3 / 3 (Roark, table 10.1): it
    # ignores the end and junction corrections, which for these flange/web
    # ratios are of order 10 %.
    j_thin = (2 * b * tf**3 + (h - 2 * tf) * tw**3) / 3
    assert p.torsion_constant_m4 == pytest.approx(j_thin, rel=0.15)
    # Warping constant of a doubly symmetric I about its shear centre (the
    # centroid): Gamma = I_z (h - t_f)^2 / 4 for thin walls (Timoshenko & Gere,
    # Theory of Elastic Stability, sec. 5.10); web and junctions add ~1 %.
    assert p.warping_constant_m6 == pytest.approx(iz * (h - tf) ** 2 / 4, rel=0.03)
    assert p.shear_centre_z_m == pytest.approx(h / 2, abs=1e-6)
    # Catalogue IPE 200 (EN 10365, with 12 mm root radii): A 28.5 cm^2,
    # I_y 1943 cm^4. Our polygon omits the radii, so it is a few % below.
    assert 0.9 * 28.5e-4 < p.area_m2 < 28.5e-4
    assert 0.93 * 1943e-8 < p.second_moment_y_m4 < 1943e-8


def test_54e1_polygon_matches_en13674_nominal_values():
    nom = load_profile("54E1")["nominal"]
    p = profile_properties("54E1")
    # The polygon approximates the EN drawing from its main dimensions; a
    # few % is what such a reconstruction can promise. Measured: A -0.5 %,
    # I_y +0.5 %, I_z +1.7 %, centroid +0.1 mm.
    assert p.area_m2 == pytest.approx(nom["area_m2"], rel=0.02)
    assert p.second_moment_y_m4 == pytest.approx(nom["second_moment_y_m4"], rel=0.02)
    assert p.second_moment_z_m4 == pytest.approx(nom["second_moment_z_m4"], rel=0.03)
    assert p.centroid_z_m - p.z_min_m == pytest.approx(nom["centroid_height_m"], abs=1.5e-3)
    assert p.z_max_m - p.z_min_m == pytest.approx(0.159, abs=1e-6)
    assert p.width_at_bottom_m == pytest.approx(0.140, abs=1e-6)
    # Mass per metre 54.77 kg/m with steel density.
    assert nom["area_m2"] * 7850 == pytest.approx(nom["mass_kg_per_m"], rel=1e-3)


def test_54e1_beam_section_uses_nominal_values():
    s = rail_54e1_section()
    assert s.area_m2 == pytest.approx(69.77e-4)
    assert s.second_moment_y_m4 == pytest.approx(2338e-8)
    assert s.bottom_m == pytest.approx(0.0751)
    assert s.top_m == pytest.approx(0.159 - 0.0751)
    # A rail's torsion constant is of the order of 2e-6 m^4 (J of the head,
    # web and foot strips, sum b t^3/3, with the head dominating).
    assert 1.0e-6 < s.torsion_constant_m4 < 3.0e-6
    # Vertical shear is carried mostly by the web: kappa_z well below 5/6.
    assert 0.2 < s.shear_area_z_m2 / s.area_m2 < 0.6


def test_rig_rail_is_about_one_fifth_of_54e1_with_a_thicker_web():
    full = profile_properties("54E1")
    rig = rig_rail_section()
    assert rig.top_m + rig.bottom_m == pytest.approx(0.159 / 5, rel=1e-6)
    # A thicker web adds area over the exact 1/25 of 54E1 and barely changes I_z.
    assert rig.area_m2 > full.area_m2 / 25
    assert rig.area_m2 < 1.2 * full.area_m2 / 25
    assert rig.second_moment_y_m4 == pytest.approx(full.second_moment_y_m4 / 625, rel=0.1)


def test_i_beam_is_far_stiffer_and_heavier_than_the_rig_rail():
    beam, rail = i_beam_section(), rig_rail_section()
    assert beam.area_m2 > 5 * rail.area_m2
    assert beam.second_moment_y_m4 > 300 * rail.second_moment_y_m4
