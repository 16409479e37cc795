"""Export of result items: JSON, CSV, NumPy and UFF (58 for FRFs, 55 for modes).

Layouts of the items are those of ``railcorr.results``. UFF files are written
with pyuff, the maintained Python reader/writer of the Universal File Format:

* ``frf`` -> one UFF 58 dataset per response row: function type 4 (frequency
  response function), abscissa in Hz (spec. data type 18), ordinate
  displacement/force in m/N (spec. data type 8 over 13), response and
  reference node = read-out position number, direction code 1/2/3 = x/y/z.
* ``modes`` -> a UFF 15 dataset with the read-out positions (x along the
  rail, m) and one UFF 55 dataset per mode (normal mode, three translations
  per node, frequency in Hz, unit modal mass: the shapes are mass-normalised).
"""

from __future__ import annotations

import csv
import io
import math
import os
import tempfile
import zipfile
from typing import Any

import numpy as np

from railcorr.results import ResultItem

from .service import array_to_npy

DIRECTION_CODES = {"x": 1, "y": 2, "z": 3}


def formats_for(item_type: str, meta: dict[str, Any], shapes: dict[str, list[int]]) -> list[str]:
    """Formats an item can be exported in."""
    formats = ["json", "npy"]
    if item_type == "table" or _axis_name(meta, shapes) is not None:
        formats.insert(1, "csv")
    if item_type == "table" and not shapes:
        formats.remove("npy")
    if item_type in ("frf", "modes"):
        formats.append("uff")
    return formats


def _axis_name(meta: dict[str, Any], shapes: dict[str, list[int]]) -> str | None:
    axis = meta.get("axis")
    if axis in shapes and len(shapes[axis]) == 1:
        return axis
    for name in ("frequency_hz", "x_m", "wavelength_m"):
        if name in shapes and len(shapes[name]) == 1:
            return name
    return None


def _finite_list(array: np.ndarray) -> list:
    """Nested lists of an array with NaN/inf as None (JSON has no NaN)."""
    arr = np.asarray(array)
    if arr.dtype.kind == "f" and not np.all(np.isfinite(arr)):
        obj = arr.astype(object)
        obj[~np.isfinite(arr)] = None
        return obj.tolist()
    return arr.tolist()


def item_to_json(item: ResultItem) -> dict[str, Any]:
    """``{"name", "type", "meta", "arrays": {name: nested list}}``; complex arrays as ``{"re", "im"}``."""
    arrays: dict[str, Any] = {}
    for name, arr in item.arrays.items():
        if np.iscomplexobj(arr):
            arrays[name] = {"re": _finite_list(arr.real), "im": _finite_list(arr.imag)}
        else:
            arrays[name] = _finite_list(arr)
    return {"name": item.name, "type": item.type, "meta": item.meta, "arrays": arrays}


def _row_label(meta: dict[str, Any], index: int) -> str:
    rows = meta.get("rows")
    if isinstance(rows, list) and index < len(rows) and isinstance(rows[index], dict):
        row = rows[index]
        if "position" in row:
            return f"p{row['position']}{row.get('direction', '')}"
        return "_".join(f"{v}" for v in row.values())
    return str(index)


def item_to_csv(item: ResultItem) -> str:
    """A CSV table: the item's axis and every array aligned with it (complex split into _re/_im).

    2D arrays give one column per row (labelled from ``meta["rows"]``, e.g.
    ``receptance_m_per_n[p3x]_re``). Tables (``meta["rows"]``) become one CSV
    row per dict. Arrays not aligned with the axis, and 3D arrays (mode
    shapes), are left out; get them as JSON or ``.npy``.
    """
    out = io.StringIO()
    writer = csv.writer(out, lineterminator="\n")
    shapes = {k: list(v.shape) for k, v in item.arrays.items()}
    axis = _axis_name(item.meta, shapes)
    if axis is None:
        rows = item.meta.get("rows") or []
        keys: list[str] = []
        for row in rows:
            for k in row:
                if k not in keys:
                    keys.append(k)
        writer.writerow(keys)
        for row in rows:
            writer.writerow([_cell(row.get(k)) for k in keys])
        return out.getvalue()
    n = item.arrays[axis].shape[0]
    headers = [axis]
    columns = [np.asarray(item.arrays[axis])]
    for name, arr in item.arrays.items():
        if name == axis:
            continue
        arr = np.asarray(arr)
        if arr.ndim >= 2 and arr.shape[0] != n and arr.shape[-1] == n:
            arr = np.moveaxis(arr, -1, 0)  # (rows, n) -> (n, rows)
        # 3D arrays (mode shapes: mode x position x direction) do not fit one
        # table; they are in the JSON and .npy forms.
        if arr.ndim == 0 or arr.ndim > 2 or arr.shape[0] != n:
            continue
        flat = arr.reshape(n, -1)
        labels = item.meta.get("energy_components") if name == "energy_fractions" else None
        for j in range(flat.shape[1]):
            if flat.shape[1] == 1:
                label = name
            elif isinstance(labels, list) and j < len(labels):
                label = f"{name}[{labels[j]}]"
            else:
                label = f"{name}[{_row_label(item.meta, j)}]"
            if np.iscomplexobj(flat):
                headers += [f"{label}_re", f"{label}_im"]
                columns += [flat[:, j].real, flat[:, j].imag]
            else:
                headers.append(label)
                columns.append(flat[:, j])
    writer.writerow(headers)
    table = np.column_stack(columns) if columns else np.zeros((0, 0))
    for line in table:
        writer.writerow([_cell(v) for v in line])
    return out.getvalue()


def _cell(value: Any) -> str:
    if value is None:
        return ""
    if isinstance(value, (float, np.floating)):
        return repr(float(value)) if math.isfinite(value) else ""
    return str(value)


def item_to_npy(item: ResultItem, array: str | None) -> tuple[bytes, str, str]:
    """``(bytes, media type, file name)``: one array as ``.npy``, or every array as ``.npz`` when none is named."""
    if array is not None:
        if array not in item.arrays:
            raise KeyError(array)
        return array_to_npy(item.arrays[array]), "application/octet-stream", f"{item.name}.{array}.npy"
    if len(item.arrays) == 1:
        (name, arr), = item.arrays.items()
        return array_to_npy(arr), "application/octet-stream", f"{item.name}.{name}.npy"
    buf = io.BytesIO()
    with zipfile.ZipFile(buf, "w", zipfile.ZIP_DEFLATED) as zf:
        for name, arr in item.arrays.items():
            zf.writestr(f"{name}.npy", array_to_npy(arr))
    return buf.getvalue(), "application/zip", f"{item.name}.npz"


def uff_datasets(item: ResultItem) -> list[dict[str, Any]]:
    """The pyuff dataset dicts of an ``frf`` (UFF 58) or ``modes`` (UFF 15 + 55) item."""
    import pyuff

    if item.type == "frf":
        freq = np.asarray(item.arrays["frequency_hz"], dtype=float)
        rec = np.atleast_2d(np.asarray(item.arrays["receptance_m_per_n"], dtype=complex))
        rows = item.meta.get("rows") or [{} for _ in range(rec.shape[0])]
        ref = item.meta.get("reference") or {}
        ref_node = int(ref.get("position", 1))
        ref_dir = DIRECTION_CODES.get(str(ref.get("direction", "x")), 1)
        uniform = freq.size > 1 and np.allclose(np.diff(freq), freq[1] - freq[0], rtol=1e-9, atol=0.0)
        sets = []
        for i in range(rec.shape[0]):
            row = rows[i] if i < len(rows) else {}
            sets.append(pyuff.prepare_58(
                binary=0,
                id1=f"{item.name} receptance",
                id2=f"x_m={row.get('x_m', '')}",
                id3="RailCorr FE",
                id4="",
                id5="",
                func_type=4,
                rsp_node=int(row.get("position", i + 1)),
                rsp_dir=DIRECTION_CODES.get(str(row.get("direction", "x")), 1),
                ref_node=ref_node,
                ref_dir=ref_dir,
                ord_data_type=6,  # complex double precision
                num_pts=int(freq.size),
                abscissa_spacing=1 if uniform else 0,
                abscissa_min=float(freq[0]) if freq.size else 0.0,
                abscissa_inc=float(freq[1] - freq[0]) if uniform else 0.0,
                abscissa_spec_data_type=18,
                abscissa_axis_units_lab="Hz",
                ordinate_spec_data_type=8,
                ordinate_axis_units_lab="m",
                orddenom_spec_data_type=13,
                orddenom_axis_units_lab="N",
                data=rec[i],
                x=freq,
            ))
        return sets
    if item.type == "modes":
        freq = np.asarray(item.arrays["frequency_hz"], dtype=float)
        shapes = np.asarray(item.arrays["shapes"], dtype=float)
        positions = np.asarray(item.arrays.get("positions_m", np.arange(shapes.shape[1])), dtype=float)
        nodes = np.arange(1, positions.size + 1, dtype=int)  # pyuff wants integer node numbers
        sets = [pyuff.prepare_15(node_nums=nodes, def_cs=np.zeros_like(nodes), disp_cs=np.zeros_like(nodes),
                                 color=np.ones_like(nodes), x=positions, y=np.zeros(positions.size),
                                 z=np.zeros(positions.size))]
        families = item.meta.get("families") or []
        for m in range(freq.size):
            label = families[m] if m < len(families) else ""
            sets.append(pyuff.prepare_55(
                id1=f"{item.name} mode {m + 1}",
                id2=str(label),
                id3="RailCorr FE",
                id4="mass-normalised railhead displacements",
                id5="",
                model_type=1,
                analysis_type=2,  # normal mode
                data_ch=2,  # 3 DOF translations per node
                spec_data_type=8,  # displacement
                data_type=2,  # real
                n_data_per_node=3,
                r1=shapes[m, :, 0], r2=shapes[m, :, 1], r3=shapes[m, :, 2],
                load_case=1,
                mode_n=m + 1,
                freq=float(freq[m]),
                modal_m=1.0,
                modal_damp_vis=0.0,
                modal_damp_his=0.0,
                node_nums=nodes,
            ))
        return sets
    raise ValueError(f"UFF export exists for frf and modes items, not {item.type}")


def item_to_uff(item: ResultItem) -> bytes:
    """The UFF file (ASCII) of an ``frf`` or ``modes`` item."""
    import pyuff

    datasets = uff_datasets(item)
    fd, path = tempfile.mkstemp(suffix=".uff")
    os.close(fd)
    os.remove(path)  # pyuff appends to an existing file; start from none
    try:
        uff = pyuff.UFF(path)
        uff.write_sets(datasets, mode="add")
        with open(path, "rb") as fh:
            return fh.read()
    finally:
        if os.path.exists(path):
            os.remove(path)
