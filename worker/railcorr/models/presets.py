"""The model presets by name: ``PRESETS[name] = (schema class, one-line description)``.

Kept in the models layer (not the CLI) so that the API, the CLI and the
dashboard read one list without importing each other. Only the schema is
imported here (pydantic, no FE or numba code), so the backend may use it.
Both presets offer ``fidelity`` "beam" or "solid" (docs/solid.md).
"""

from __future__ import annotations

from ..schema import RigModel, TrackModel

PRESETS = {
    "paper-track": (TrackModel, "Ballasted track of paper section 2.1.1: 20.54 m 54E1 rail, 34 spans of 0.6 m."),
    "paper-rig": (RigModel, "Laboratory rig of paper section 2.3: 1.6 m 1/5-scale rail, 8 constraints on an I-beam."),
}

__all__ = ["PRESETS"]
