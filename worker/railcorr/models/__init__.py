"""Model presets: ``build_model(spec)`` turns a validated schema model into an :class:`FEModel`.

``paper-track`` (:mod:`.track`) and ``paper-rig`` (:mod:`.rig`); the vehicle
of the rolling studies lives in :mod:`.vehicle` (another module's concern).
"""

from __future__ import annotations

from ..fe.model import FAMILY_NAMES, FEModel
from ..schema import RigModel, TrackModel


def build_model(spec: TrackModel | RigModel) -> FEModel:
    """Assemble the FE model of a validated model spec (SI units throughout)."""
    if isinstance(spec, TrackModel):
        from .track import build_track

        return build_track(spec)
    if isinstance(spec, RigModel):
        from .rig import build_rig

        return build_rig(spec)
    raise TypeError(f"unknown model spec {type(spec).__name__}")


__all__ = ["build_model", "FEModel", "FAMILY_NAMES"]
