"""The geometry mapping table: measured channels -> model positions and axes.

A row ``{"node": 3, "direction": 1, "position": 3, "axis": "x"}`` says
that the channel of UFF node 3 in direction code 1 (+x) is the model's
read-out position 3 in x. A negative direction code (e.g. -3, an
accelerometer mounted upside down) maps to the same axis with the sign
flipped, so that every stored response is along the model's +axis.

Default of both presets (``paper-rig``: 10 positions, ``paper-track``: 20):
node i = position i, codes 1/2/3 = x/y/z (the numbering of the FRF and time
UFF exports). Positions along the rail come from the preset's layout.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Sequence

import numpy as np

from .records import AXES, Channel, MeasurementError, direction_label

__all__ = ["MappedChannel", "model_positions_m", "default_mapping", "map_channel", "map_channels"]


@dataclass
class MappedChannel:
    """Where a measured channel sits on the model."""

    position: int
    axis: str
    sign: float
    x_m: float


def model_positions_m(model_spec: Any) -> np.ndarray:
    """Read-out positions (m) of a model spec, without building the FE model."""
    if getattr(model_spec, "preset", None) == "paper-track":
        from ..track_layout import layout

        return np.asarray(layout(model_spec)["positions_m"], dtype=float)
    from ..models.rig import layout

    return np.asarray(layout(model_spec)["positions_m"], dtype=float)


def default_mapping(model_spec: Any) -> list[dict[str, Any]]:
    """The preset's default table: node i = position i, codes 1/2/3 = x/y/z."""
    count = model_positions_m(model_spec).size
    return [{"node": i, "direction": code, "position": i, "axis": AXES[code]} for i in range(1, count + 1) for code in (1, 2, 3)]


def _table(model_spec: Any, mapping: Sequence[Any] | None) -> dict[tuple[int, int], tuple[int, str]]:
    rows = default_mapping(model_spec) if not mapping else [m if isinstance(m, dict) else m.model_dump() for m in mapping]
    table = {}
    for row in rows:
        table[(int(row["node"]), abs(int(row["direction"])))] = (int(row["position"]), str(row["axis"]), int(np.sign(row["direction"])))
    return table


def map_channel(channel: Channel, model_spec: Any, mapping: Sequence[Any] | None = None, *, what: str = "channel") -> MappedChannel:
    """Map one channel; an unmapped channel is an error naming it."""
    positions = model_positions_m(model_spec)
    table = _table(model_spec, mapping)
    key = (channel.node, abs(channel.direction))
    if key not in table:
        raise MeasurementError(
            f"{what} {channel.label}", "mapping",
            f"no row of the mapping table for node {channel.node} direction {direction_label(channel.direction)} "
            f"(the default maps nodes 1-{positions.size} to the positions of '{model_spec.preset}')",
        )
    position, axis, table_sign = table[key]
    if not 1 <= position <= positions.size:
        raise MeasurementError(f"{what} {channel.label}", "mapping.position",
                               f"position {position} outside 1-{positions.size} of '{model_spec.preset}'")
    sign = float(np.sign(channel.direction)) * table_sign
    return MappedChannel(position=position, axis=axis, sign=sign, x_m=float(positions[position - 1]))


def map_channels(channels: Sequence[Channel], model_spec: Any, mapping: Sequence[Any] | None = None) -> list[MappedChannel]:
    """Map every response channel; two channels on one position and axis is an error."""
    out = [map_channel(ch, model_spec, mapping) for ch in channels]
    seen: dict[tuple[int, str], Channel] = {}
    for ch, m in zip(channels, out):
        key = (m.position, m.axis)
        if key in seen:
            raise MeasurementError(f"channel {ch.label}", "mapping",
                                   f"maps to position {m.position} {m.axis}, as does {seen[key].label}")
        seen[key] = ch
    return out
