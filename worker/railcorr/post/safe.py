"""Dispersion curves of a free rail by the semi-analytical finite element (SAFE) method.

The rail is an infinite prism along x; a wave ``u(x, y, z, t) = U(y, z)
exp(i (k x - omega t))`` on the section's quad mesh (the same gmsh mesh the
hex8 solid is extruded from, :mod:`railcorr.fe.solid_mesh`) gives, for each
real wavenumber ``k`` (rad/m), the Hermitian eigenproblem

    [K0 + i k K1 + k^2 K2] U = omega^2 M U,

with bilinear quads (2 x 2 Gauss), three displacement components per node
(Gavric, J. Sound Vib. 185, 1995; Hayashi, Song & Rose, Ultrasonics 41,
2003). Strains (Voigt ``exx, eyy, ezz, gxy, gyz, gzx``) split into the part
from the in-plane derivatives (``B1``) and the part from d/dx = i k
(``B2``): ``K0 = int B1^T D B1``, ``K1 = int (B1^T D B2 - B2^T D B1)``,
``K2 = int B2^T D B2``, ``M = int rho N^T N``. Each eigenvector's kinetic
energy split by component (x, y, z) labels the branch.

The chain model's modes of a free rail of length L are standing waves; the
longitudinal ones sit at k = n pi / L, the bending ones near the free-free
beam roots (beta_n L = 4.730, 7.853, ...), and the paper (Fig. 11) places
measured modes at k = N pi / L. Units SI: m, Pa, kg/m^3, rad/m, Hz.
A half section (``half=True``, the mesh's y >= 0 part) keeps the symmetric
waves (u_y = 0 on y = 0): longitudinal and vertical bending.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.linalg as sla

from ..fe.hex8 import elasticity_matrix
from ..fe.solid_mesh import SectionQuadMesh

_G = 1.0 / np.sqrt(3.0)
_QUAD_NAT = np.array([[-1, -1], [1, -1], [1, 1], [-1, 1]], float)


@dataclass
class Dispersion:
    """``frequency_hz`` (nk, nb) of the lowest ``nb`` branches at ``wavenumber_rad_per_m`` (nk,);
    ``energy_xyz`` (nk, nb, 3) kinetic-energy fractions in x, y, z."""

    wavenumber_rad_per_m: np.ndarray
    frequency_hz: np.ndarray
    energy_xyz: np.ndarray

    def branch(self, component: int, threshold: float = 0.5) -> list[np.ndarray]:
        """Per k, the frequencies whose energy in ``component`` (0 x, 1 y, 2 z) exceeds ``threshold``."""
        return [f[e[:, component] > threshold] for f, e in zip(self.frequency_hz, self.energy_xyz)]


def safe_matrices(section: SectionQuadMesh, young_pa: float, poisson_ratio: float, density_kg_per_m3: float):
    """``K0, K1, K2, M`` (dense, 3 n x 3 n, dof ``3 node + c``) of the section mesh (see module docstring)."""
    yz = np.asarray(section.nodes_yz_m, float)
    n = len(yz)
    D = elasticity_matrix(young_pa, poisson_ratio)
    K0 = np.zeros((3 * n, 3 * n))
    K1 = np.zeros((3 * n, 3 * n))
    K2 = np.zeros((3 * n, 3 * n))
    M = np.zeros((3 * n, 3 * n))
    for q in np.asarray(section.quads, int):
        xy = yz[q]
        dofs = (3 * q[:, None] + np.arange(3)).ravel()
        k0 = np.zeros((12, 12))
        k1 = np.zeros((12, 12))
        k2 = np.zeros((12, 12))
        m = np.zeros((12, 12))
        for gx in (-_G, _G):
            for gy in (-_G, _G):
                N = 0.25 * (1 + _QUAD_NAT[:, 0] * gx) * (1 + _QUAD_NAT[:, 1] * gy)
                dN = np.column_stack([0.25 * _QUAD_NAT[:, 0] * (1 + _QUAD_NAT[:, 1] * gy), 0.25 * _QUAD_NAT[:, 1] * (1 + _QUAD_NAT[:, 0] * gx)])
                J = dN.T @ xy  # d(y, z)/d(xi, eta)
                det = np.linalg.det(J)
                if det <= 0:
                    raise ValueError("safe: quad with non-positive Jacobian (clockwise node order?)")
                g = np.linalg.solve(J, dN.T).T  # (4, 2): dN/dy, dN/dz
                B1 = np.zeros((6, 12))
                B2 = np.zeros((6, 12))
                B1[1, 1::3] = g[:, 0]  # eyy = dv/dy
                B1[2, 2::3] = g[:, 1]  # ezz = dw/dz
                B1[3, 0::3] = g[:, 0]  # gxy = du/dy + i k v
                B1[4, 1::3] = g[:, 1]  # gyz = dv/dz + dw/dy
                B1[4, 2::3] = g[:, 0]
                B1[5, 0::3] = g[:, 1]  # gzx = du/dz + i k w
                B2[0, 0::3] = N  # exx = i k u
                B2[3, 1::3] = N
                B2[5, 2::3] = N
                k0 += B1.T @ D @ B1 * det
                k1 += (B1.T @ D @ B2 - B2.T @ D @ B1) * det
                k2 += B2.T @ D @ B2 * det
                nn = np.outer(N, N) * det * density_kg_per_m3
                for c in range(3):
                    m[c::3, c::3] += nn
        ix = np.ix_(dofs, dofs)
        K0[ix] += k0
        K1[ix] += k1
        K2[ix] += k2
        M[ix] += m
    return K0, K1, K2, M


def safe_dispersion(
    section: SectionQuadMesh,
    wavenumbers_rad_per_m,
    young_pa: float = 210e9,
    poisson_ratio: float = 0.3,
    density_kg_per_m3: float = 7850.0,
    branches: int = 12,
    half: bool = False,
) -> Dispersion:
    """The lowest ``branches`` frequencies at each wavenumber (module docstring)."""
    K0, K1, K2, M = safe_matrices(section, young_pa, poisson_ratio, density_kg_per_m3)
    keep = np.ones(K0.shape[0], bool)
    if half:
        keep[3 * np.flatnonzero(np.abs(section.nodes_yz_m[:, 0]) < 1e-9) + 1] = False
    ix = np.ix_(keep, keep)
    K0, K1, K2, M = K0[ix], K1[ix], K2[ix], M[ix]
    comp = np.tile(np.arange(3), len(section.nodes_yz_m))[keep]
    ks = np.atleast_1d(np.asarray(wavenumbers_rad_per_m, float))
    freq = np.zeros((ks.size, branches))
    energy = np.zeros((ks.size, branches, 3))
    for a, k in enumerate(ks):
        A = K0 + 1j * k * K1 + k * k * K2
        vals, vecs = sla.eigh(0.5 * (A + A.conj().T), M, subset_by_index=(0, branches - 1))
        freq[a] = np.sqrt(np.clip(vals, 0.0, None)) / (2 * np.pi)
        ke = np.real(np.conj(vecs) * (M @ vecs))
        for c in range(3):
            energy[a, :, c] = ke[comp == c].sum(axis=0)
        energy[a] /= energy[a].sum(axis=1, keepdims=True)
    return Dispersion(ks, freq, energy)
