"""Wheel-rail contact: Hertz normal contact, Kalker's creep coefficients, FASTSIM.

Axes follow the project: x longitudinal (rolling direction), y lateral,
z vertical up. Everything is SI (m, N, Pa).
"""

from .hertz import HertzContact, hertz_contact, wheel_rail_hertz
from .kalker import kalker_coefficients
from .fastsim import FastsimResult, fastsim

__all__ = [
    "HertzContact",
    "hertz_contact",
    "wheel_rail_hertz",
    "kalker_coefficients",
    "FastsimResult",
    "fastsim",
]
