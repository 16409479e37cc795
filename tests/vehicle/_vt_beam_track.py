"""A small 2D test track for the transient: Euler-Bernoulli frame elements
(axial u, deflection w, slope theta = dw/dx per node) on a continuous Winkler
foundation (vertical k_z and longitudinal k_x per metre, with dampers of the
same distribution), written independently of the project's FE core so the
transient solver can be checked against closed-form beam results.

The railhead-top point lies ``head_offset_m`` above the neutral axis, so its
longitudinal displacement is ``u - h * dw/dx`` (plane sections).
"""

from __future__ import annotations

import numpy as np
import scipy.linalg as sla
import scipy.sparse as sp


class BeamTrack:
    def __init__(self, length_m=10.0, element_m=0.05, ei=4.9e6, ea=1.47e9, mass_per_m=54.77,
                 kz_per_m2=1.0e8, kx_per_m2=1.0e7, cz_per_m2=0.0, cx_per_m2=0.0, head_offset_m=0.08,
                 support_spacing_m=None, support_kz=6e7, support_cz=5e4, support_kx=1e8, support_cx=5e3,
                 foot_offset_m=0.075):
        self.length_m = length_m
        self.h = head_offset_m
        ne = int(round(length_m / element_m))
        self.le = le = length_m / ne
        self.nodes = np.linspace(0.0, length_m, ne + 1)
        n = 3 * (ne + 1)
        kb = ei / le**3 * np.array([[12, 6 * le, -12, 6 * le], [6 * le, 4 * le**2, -6 * le, 2 * le**2],
                                    [-12, -6 * le, 12, -6 * le], [6 * le, 2 * le**2, -6 * le, 4 * le**2]])
        herm = le / 420 * np.array([[156, 22 * le, 54, -13 * le], [22 * le, 4 * le**2, 13 * le, -3 * le**2],
                                    [54, 13 * le, 156, -22 * le], [-13 * le, -3 * le**2, -22 * le, 4 * le**2]])
        lin = le / 6 * np.array([[2.0, 1.0], [1.0, 2.0]])
        ka = ea / le * np.array([[1.0, -1.0], [-1.0, 1.0]])
        K = np.zeros((n, n))
        M = np.zeros((n, n))
        C = np.zeros((n, n))
        for e in range(ne):
            bend = [3 * e + 1, 3 * e + 2, 3 * e + 4, 3 * e + 5]
            ax = [3 * e, 3 * e + 3]
            K[np.ix_(bend, bend)] += kb + kz_per_m2 * herm
            M[np.ix_(bend, bend)] += mass_per_m * herm
            C[np.ix_(bend, bend)] += cz_per_m2 * herm
            K[np.ix_(ax, ax)] += ka + kx_per_m2 * lin
            M[np.ix_(ax, ax)] += mass_per_m * lin
            C[np.ix_(ax, ax)] += cx_per_m2 * lin
        if support_spacing_m:
            # Discrete supports at the rail foot (foot_offset_m below the neutral
            # axis): the longitudinal spring acts on u_foot = u + h_f dw/dx,
            # which couples compression and bending as in the real track.
            for xs in np.arange(support_spacing_m / 2, length_m, support_spacing_m):
                node = int(round(xs / le))
                w = 3 * node + 1
                K[w, w] += support_kz
                C[w, w] += support_cz
                g = np.zeros(n)
                g[3 * node] = 1.0
                g[3 * node + 2] = foot_offset_m
                K += support_kx * np.outer(g, g)
                C += support_cx * np.outer(g, g)
        self.K, self.M, self.C = K, M, sp.csr_matrix(C)
        self.n = n

    def modes(self, fmax_hz=None):
        """All mass-normalised modes (dense eigensolver), optionally up to fmax_hz."""
        w2, phi = sla.eigh(self.K, self.M)
        f = np.sqrt(np.maximum(w2, 0)) / (2 * np.pi)
        if fmax_hz is not None:
            keep = f <= fmax_hz
            f, phi = f[keep], phi[:, keep]
        return f, phi

    def displacement_operator(self, x_m, direction, where="head_top"):
        # "head_top" (offset h above the neutral axis) or "axis" (offset 0)
        h = {"head_top": self.h, "axis": 0.0}[where]
        x_m = np.atleast_1d(np.asarray(x_m, dtype=float))
        rows, cols, vals = [], [], []
        for r, x in enumerate(x_m):
            e = min(int(x / self.le), len(self.nodes) - 2)
            s = (x - self.nodes[e]) / self.le
            le = self.le
            if direction == "z":
                shape = [1 - 3 * s**2 + 2 * s**3, le * (s - 2 * s**2 + s**3), 3 * s**2 - 2 * s**3, le * (-s**2 + s**3)]
                dofs = [3 * e + 1, 3 * e + 2, 3 * e + 4, 3 * e + 5]
            elif direction == "x":
                slope = [(-6 * s + 6 * s**2) / le, 1 - 4 * s + 3 * s**2, (6 * s - 6 * s**2) / le, -2 * s + 3 * s**2]
                shape = [1 - s, s] + [-h * v for v in slope]
                dofs = [3 * e, 3 * e + 3, 3 * e + 1, 3 * e + 2, 3 * e + 4, 3 * e + 5]
            else:
                raise ValueError(direction)
            rows += [r] * len(dofs)
            cols += dofs
            vals += shape
        return sp.csr_matrix((vals, (rows, cols)), shape=(len(x_m), self.n))
