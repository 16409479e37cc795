"""8-node hexahedron (trilinear, 2x2x2 Gauss), isotropic linear elastic, vectorised.

All quantities SI: coordinates in m, Young's modulus in Pa, density in
kg/m^3; stiffness in N/m, mass in kg. Every function works on a stack of
``ne`` elements and returns ``(ne, 24, 24)`` arrays. The element DOF order
is node-major: ``(u, v, w)`` of node 0, then node 1, ... (displacements along
+x, +y, +z). The node order is the usual one of the natural cube
``(xi, eta, zeta)``: nodes 0-3 on ``zeta = -1`` counter-clockwise seen from
``+zeta`` starting at ``(-1, -1)``, nodes 4-7 above them on ``zeta = +1``.
Strains in Voigt order ``(exx, eyy, ezz, gxy, gyz, gzx)`` with engineering
shear strains.

Stiffness options:

* ``incompatible=True`` (default): Wilson's incompatible modes
  ``1 - xi^2, 1 - eta^2, 1 - zeta^2`` for each displacement component (9
  internal DOFs per element), condensed statically element by element. The
  derivatives of the bubble modes use the Jacobian at the element centre,
  scaled by ``det J0 / det J`` (Taylor, Beresford & Wilson, Int. J. Numer.
  Meth. Eng. 10, 1976), so their strain integrates to zero over any element
  shape and a constant-strain state is reproduced exactly on distorted
  meshes (patch test). This removes the shear locking of the trilinear
  element in bending (Cook, Malkus, Plesha & Witt, *Concepts and
  Applications of FEA*, 4th ed., sec. 6.7).
* ``incompatible=False``: the plain fully integrated trilinear element,
  which locks in bending (kept as the reference of the locking test).
"""

from __future__ import annotations

import numpy as np

#: Natural coordinates of the 8 nodes (node order of the module docstring).
NODE_NATURAL = np.array(
    [[-1, -1, -1], [1, -1, -1], [1, 1, -1], [-1, 1, -1], [-1, -1, 1], [1, -1, 1], [1, 1, 1], [-1, 1, 1]], dtype=float
)

_G = 1.0 / np.sqrt(3.0)
#: 2x2x2 Gauss points (weights all 1).
GAUSS_POINTS = NODE_NATURAL * _G


def shape_functions(natural):
    """Trilinear shape functions ``(npts, 8)`` and their natural derivatives ``(npts, 8, 3)``."""
    p = np.atleast_2d(np.asarray(natural, float))
    s = 1.0 + p[:, None, :] * NODE_NATURAL[None, :, :]  # (npts, 8, 3): 1 + xi_a xi
    n = 0.125 * s[..., 0] * s[..., 1] * s[..., 2]
    dn = np.empty(p.shape[:1] + (8, 3))
    dn[..., 0] = 0.125 * NODE_NATURAL[:, 0] * s[..., 1] * s[..., 2]
    dn[..., 1] = 0.125 * NODE_NATURAL[:, 1] * s[..., 0] * s[..., 2]
    dn[..., 2] = 0.125 * NODE_NATURAL[:, 2] * s[..., 0] * s[..., 1]
    return n, dn


def elasticity_matrix(young_pa: float, poisson_ratio: float) -> np.ndarray:
    """Isotropic 6x6 constitutive matrix (Pa), Voigt order with engineering shear."""
    lam = young_pa * poisson_ratio / ((1 + poisson_ratio) * (1 - 2 * poisson_ratio))
    mu = young_pa / (2 * (1 + poisson_ratio))
    d = np.zeros((6, 6))
    d[:3, :3] = lam
    d[np.arange(3), np.arange(3)] += 2 * mu
    d[np.arange(3, 6), np.arange(3, 6)] = mu
    return d


def _strain_operator(dndx):
    """B ``(ne, 6, 3 n)`` from shape-function gradients ``dndx`` ``(ne, n, 3)``."""
    ne, n, _ = dndx.shape
    b = np.zeros((ne, 6, 3 * n))
    gx, gy, gz = dndx[..., 0], dndx[..., 1], dndx[..., 2]
    b[:, 0, 0::3] = gx
    b[:, 1, 1::3] = gy
    b[:, 2, 2::3] = gz
    b[:, 3, 0::3] = gy
    b[:, 3, 1::3] = gx
    b[:, 4, 1::3] = gz
    b[:, 4, 2::3] = gy
    b[:, 5, 0::3] = gz
    b[:, 5, 2::3] = gx
    return b


def _jacobian(xyz_m, dn):
    """J[e, k, j] = d x_j / d xi_k at one point (``dn`` (8, 3))."""
    return np.einsum("ak,eaj->ekj", dn, xyz_m)


def hex8_stiffness(xyz_m, young_pa: float, poisson_ratio: float, incompatible: bool = True) -> np.ndarray:
    """Element stiffness matrices ``(ne, 24, 24)`` in N/m.

    ``xyz_m``: ``(ne, 8, 3)`` node coordinates (m) in the node order of the
    module docstring (positive Jacobian required; a ValueError otherwise).
    """
    xyz = np.asarray(xyz_m, float)
    if xyz.ndim == 2:
        xyz = xyz[None]
    ne = xyz.shape[0]
    d = elasticity_matrix(young_pa, poisson_ratio)
    _, dn_all = shape_functions(GAUSS_POINTS)
    _, dn0 = shape_functions(np.zeros(3))
    j0 = _jacobian(xyz, dn0[0])
    det0 = np.linalg.det(j0)
    inv0 = np.linalg.inv(j0)
    kcc = np.zeros((ne, 24, 24))
    kci = np.zeros((ne, 24, 9))
    kii = np.zeros((ne, 9, 9))
    for g, point in enumerate(GAUSS_POINTS):
        jac = _jacobian(xyz, dn_all[g])
        det = np.linalg.det(jac)
        if np.any(det <= 0):
            raise ValueError("hex8: non-positive Jacobian (check the node order)")
        dndx = np.einsum("ejk,ak->eaj", np.linalg.inv(jac), dn_all[g])
        b = _strain_operator(dndx)
        db = np.einsum("ij,ejk->eik", d, b)
        kcc += np.einsum("eji,ejk->eik", b, db) * det[:, None, None]
        if incompatible:
            # Bubble P_m = 1 - xi_m^2: dP_m/dxi_k = -2 xi_m delta_mk. Taylor's
            # correction: centre Jacobian, scaled by det J0 / det J, so that
            # the integral of the bubble strains over the element vanishes.
            dp = np.diag(-2.0 * point)  # (3 modes, 3 natural derivatives)
            dpdx = np.einsum("ejk,mk->emj", inv0, dp) * (det0 / det)[:, None, None]
            bi = _strain_operator(dpdx)
            dbi = np.einsum("ij,ejk->eik", d, bi)
            kci += np.einsum("eji,ejk->eik", b, dbi) * det[:, None, None]
            kii += np.einsum("eji,ejk->eik", bi, dbi) * det[:, None, None]
    if incompatible:
        kcc -= np.einsum("eij,ejk->eik", kci, np.linalg.solve(kii, np.transpose(kci, (0, 2, 1))))
    return 0.5 * (kcc + np.transpose(kcc, (0, 2, 1)))


def hex8_mass(xyz_m, density_kg_per_m3: float, lumped: bool = False) -> np.ndarray:
    """Element mass matrices ``(ne, 24, 24)`` in kg, consistent or lumped.

    Lumped: row sums of the consistent matrix on the diagonal (positive for
    the trilinear hexahedron; preserves the element mass exactly).
    """
    xyz = np.asarray(xyz_m, float)
    if xyz.ndim == 2:
        xyz = xyz[None]
    ne = xyz.shape[0]
    n_all, dn_all = shape_functions(GAUSS_POINTS)
    m8 = np.zeros((ne, 8, 8))
    for g in range(8):
        det = np.linalg.det(_jacobian(xyz, dn_all[g]))
        m8 += np.outer(n_all[g], n_all[g])[None] * det[:, None, None]
    m8 *= density_kg_per_m3
    if lumped:
        m8 = np.einsum("eab,ab->eab", np.broadcast_to(m8.sum(axis=2)[:, :, None], m8.shape), np.eye(8))
    m = np.zeros((ne, 24, 24))
    for c in range(3):
        m[:, c::3, c::3] = m8
    return m


def hex8_volume(xyz_m) -> np.ndarray:
    """Element volumes ``(ne,)`` in m^3 (2x2x2 Gauss, exact for the trilinear map)."""
    xyz = np.asarray(xyz_m, float)
    if xyz.ndim == 2:
        xyz = xyz[None]
    _, dn_all = shape_functions(GAUSS_POINTS)
    return sum(np.linalg.det(_jacobian(xyz, dn_all[g])) for g in range(8))
