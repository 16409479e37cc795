"""Shared helpers for the FE-core and modal tests: small beam models built from the FE core."""

from __future__ import annotations

import os

import numpy as np
import pytest

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

from railcorr.fe.assembly import BeamSection, Material, Structure  # noqa: E402

STEEL = Material(young_modulus_pa=210e9, poisson_ratio=0.3, density_kg_per_m3=7850.0)


def rectangle_section(width_m: float, height_m: float, kappa: float = 5.0 / 6.0) -> BeamSection:
    """Textbook rectangle: A = b h, I = b h^3 / 12, shear area kappa A, J by the thin-strip series."""
    b, h = width_m, height_m
    a, t = max(b, h), min(b, h)
    n = np.arange(1, 40, 2)
    j = a * t**3 / 3 * (1 - 192 / np.pi**5 * t / a * np.sum(np.tanh(n * np.pi * a / (2 * t)) / n**5))
    return BeamSection(
        area_m2=b * h,
        second_moment_y_m4=b * h**3 / 12,
        second_moment_z_m4=h * b**3 / 12,
        torsion_constant_m4=j,
        shear_area_y_m2=kappa * b * h,
        shear_area_z_m2=kappa * b * h,
        top_m=h / 2,
        bottom_m=h / 2,
        width_bottom_m=b,
    )


def beam_structure(length_m: float, elements: int, section: BeamSection, material: Material = STEEL, lumped=False):
    """A straight beam along x from 0 to ``length_m`` with equal elements; returns (structure, nodes, x)."""
    x = np.linspace(0.0, length_m, elements + 1)
    s = Structure()
    nodes = s.add_nodes(np.column_stack([x, np.zeros_like(x), np.zeros_like(x)]))
    s.add_beams(nodes[:-1], nodes[1:], section, material, lumped=lumped)
    return s, nodes, x


@pytest.fixture
def steel():
    return STEEL
