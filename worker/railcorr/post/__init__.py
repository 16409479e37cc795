"""Post-processing of FRFs: H1 estimation (paper Eq. 2), ODS (Eq. 3), peaks, dispersion points.

Pure numpy/scipy; no FE code, so it also serves measured signals.
"""
