"""``.npy`` bytes of arrays, without pickle: the storage form of result arrays.

Its own module so that the service layer and the exports both use it without
importing each other.
"""

from __future__ import annotations

import io

import numpy as np


def array_to_npy(array: np.ndarray) -> bytes:
    """``.npy`` bytes of an array, written without pickle."""
    buf = io.BytesIO()
    np.save(buf, np.ascontiguousarray(array), allow_pickle=False)
    return buf.getvalue()


def npy_to_array(data: bytes) -> np.ndarray:
    """An array back from ``.npy`` bytes (``allow_pickle=False``: bytes are never code)."""
    return np.load(io.BytesIO(data), allow_pickle=False)
