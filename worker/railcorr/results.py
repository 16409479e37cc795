"""Containers for what a study produces, and their on-disk form.

A study returns a :class:`StudyResult`: a JSON ``summary`` (what
``railcorr run`` prints) and named :class:`ResultItem` objects holding
NumPy arrays. The CLI writes them as ``.npz`` (no pickle) plus JSON metadata;
the worker stores the same items in the database; the API exports them.

Conventions every producer follows so that generic exporters work:

``type``
    One of :data:`RESULT_TYPES`.
``arrays``
    Named real or complex NumPy arrays (no object arrays). The name carries
    the unit (``frequency_hz``, ``receptance_m_per_n``, ``x_m``).
``meta``
    JSON-serialisable: ``axis`` names the 1D array that is the abscissa of
    the item; ``columns`` lists arrays that are functions of it; for 2D arrays
    ``rows`` labels their first axis (one dict per row, e.g. position and
    direction); free text in ``description``.

Type-specific layout:

``frf``
    ``frequency_hz`` (nf,), ``receptance_m_per_n`` complex (nr, nf), optional
    ``coherence`` (nr, nf); ``meta["rows"]`` = one
    ``{"position": int, "direction": "x|y|z", "x_m": float}`` per response,
    ``meta["reference"]`` = ``{"position", "direction", "x_m"}``.
``ods``
    ``frequency_hz`` (nf,), ``positions_m`` (np,), ``values_m_per_n`` (nf, np)
    = Im(receptance) at each position (paper Eq. 3); ``meta["direction"]``.
``modes``
    ``frequency_hz`` (nm,), ``energy_fractions`` (nm, 5) in the order of
    ``meta["energy_components"]`` (longitudinal, vertical, lateral, torsion,
    other),
    ``positions_m`` (np,), ``shapes`` (nm, np, 3) mass-normalised railhead
    displacements in x, y, z; ``meta["families"]`` = one label per mode.
``signals``
    An abscissa named by ``meta["axis"]`` — ``x_m`` (wheel position along the
    rail) or ``time_s`` — and 1D columns of equal length (e.g.
    ``normal_force_n``, ``longitudinal_force_n`` and band-passed ones).
``spectrum``
    ``wavelength_m`` (n,) and PSD columns (unit in the name), plus
    ``meta["peaks"]``.
``table``
    ``meta["rows"]``: a list of flat dicts of scalars (a results table).
"""

from __future__ import annotations

import json
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

RESULT_TYPES = ("frf", "ods", "modes", "signals", "spectrum", "table")


@dataclass
class ResultItem:
    """One named result of a study (see the module docstring for layouts)."""

    name: str
    type: str
    arrays: dict[str, np.ndarray] = field(default_factory=dict)
    meta: dict[str, Any] = field(default_factory=dict)

    def __post_init__(self) -> None:
        if self.type not in RESULT_TYPES:
            raise ValueError(f"result type must be one of {RESULT_TYPES}, got {self.type!r}")
        for key, value in list(self.arrays.items()):
            arr = np.asarray(value)
            if arr.dtype == object:
                raise ValueError(f"result {self.name}: array {key} has dtype object")
            self.arrays[key] = arr


@dataclass
class StudyResult:
    """What a study returns: the JSON summary and the array results."""

    summary: dict[str, Any]
    items: list[ResultItem] = field(default_factory=list)

    def item(self, name: str) -> ResultItem:
        for it in self.items:
            if it.name == name:
                return it
        raise KeyError(name)

    def write(self, out_dir: str | Path) -> None:
        """Write ``summary.json`` and, per item, ``NAME.npz`` + ``NAME.json``."""
        out = Path(out_dir)
        out.mkdir(parents=True, exist_ok=True)
        (out / "summary.json").write_text(json.dumps(self.summary, indent=2))
        for it in self.items:
            np.savez(out / f"{it.name}.npz", **it.arrays)
            (out / f"{it.name}.json").write_text(
                json.dumps({"name": it.name, "type": it.type, "meta": it.meta}, indent=2)
            )


def read_item(directory: str | Path, name: str) -> ResultItem:
    """Read back an item written by :meth:`StudyResult.write` (``allow_pickle=False``)."""
    d = Path(directory)
    head = json.loads((d / f"{name}.json").read_text())
    with np.load(d / f"{name}.npz", allow_pickle=False) as data:
        arrays = {k: data[k] for k in data.files}
    return ResultItem(name=head["name"], type=head["type"], arrays=arrays, meta=head["meta"])


def scalar_summary(summary: Any, prefix: str = "") -> dict[str, float]:
    """The numeric scalars of a study summary as ``{"a.b": value}``.

    Lists and booleans are skipped; nested dicts give dotted names. This is
    the row of a sweep's results table, locally and in the service.
    """
    out: dict[str, float] = {}
    if not isinstance(summary, dict):
        return out
    for key, value in summary.items():
        name = f"{prefix}{key}"
        if isinstance(value, bool):
            continue
        if isinstance(value, (int, float)):
            out[name] = float(value)
        elif isinstance(value, dict):
            out.update(scalar_summary(value, name + "."))
    return out

