"""Measured hammer tests: readers (UFF 58 time records, CSV with units, .npz),
the geometry mapping table, and processing into the items of a hammer test.

numpy, scipy and pyuff only (no numba): the web backend imports it. See
docs/measurements.md.
"""

from .records import MeasurementError, TimeRecords

__all__ = ["MeasurementError", "TimeRecords"]
