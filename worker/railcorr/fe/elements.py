"""Element matrices of the FE core, vectorised over elements.

Conventions (used everywhere in :mod:`railcorr.fe`):

* Global axes: x longitudinal (along the rail, rolling direction), y lateral,
  z vertical up. Units SI (m, kg, N, Pa, rad).
* Every node carries 6 dofs in the order ``(u, v, w, theta_x, theta_y, theta_z)``:
  translations along x, y, z (m) and right-handed rotations about x, y, z (rad).
* Beam elements lie along the global x axis (rails and the rig's I-beam are
  straight and parallel to x), so element and global axes coincide and no
  rotation matrix is needed. With right-handed rotations the Euler-Bernoulli
  kinematics are ``theta_z = +dv/dx`` and ``theta_y = -dw/dx``.
* Bending in the vertical x-z plane (w, theta_y) uses the second moment about
  the y axis ``second_moment_y_m4`` (the rail's "vertical" I, 2338 cm^4 for
  54E1); bending in the lateral x-y plane (v, theta_z) uses the second moment
  about z, ``second_moment_z_m4`` (the "lateral" I, 419.2 cm^4).

The Timoshenko beam uses the interdependent (exact static) interpolation of
Przemieniecki (Theory of Matrix Structural Analysis, 1968, sec. 5.6) and
Friedman & Kosmatka (Computers & Structures 47, 1993): cubic deflection and
quadratic rotation fields that depend on the shear parameter
``phi = 12 E I / (G A_s L^2)``. The stiffness and the consistent mass
(translational plus rotary inertia) are integrated numerically from those
shape functions with 4-point Gauss quadrature, exact for the degree-6
polynomial products involved. For ``phi -> 0`` they reduce to the classical
Hermite (Euler-Bernoulli) matrices, which the tests check.

Torsion is Saint-Venant (linear twist) in the 12-dof element; rails use
:func:`warping_torsion_matrices` (Vlasov, twist and twist rate) instead,
assembled by :meth:`railcorr.fe.assembly.Structure.add_beams`.
"""

from __future__ import annotations

import numpy as np

DOF_PER_NODE = 6
_GAUSS_X, _GAUSS_W = np.polynomial.legendre.leggauss(4)
#: Gauss abscissae mapped onto xi in [0, 1] and weights summing to 1.
_XI = 0.5 * (_GAUSS_X + 1.0)
_WXI = 0.5 * _GAUSS_W


def _bending_shape_functions(length_m: np.ndarray, phi: np.ndarray):
    """Timoshenko shape functions of one bending plane at the Gauss points.

    Generalised dofs are ``(w1, psi1, w2, psi2)`` with ``psi = dw/dx`` in the
    Euler-Bernoulli limit (the section rotation in the shear-deformable
    case). Returns ``Nw, dNw, Npsi, dNpsi`` each of shape (ne, ng, 4):
    deflection, its x derivative (1/m), rotation (1/m for w dofs, - for psi
    dofs) and its x derivative.
    """
    L = length_m[:, None]
    p = phi[:, None]
    xi = _XI[None, :]
    c = 1.0 / (1.0 + p)
    Nw = np.stack(
        [
            c * (2 * xi**3 - 3 * xi**2 - p * xi + 1 + p),
            c * L * (xi**3 - (2 + p / 2) * xi**2 + (1 + p / 2) * xi),
            c * (-2 * xi**3 + 3 * xi**2 + p * xi),
            c * L * (xi**3 - (1 - p / 2) * xi**2 - (p / 2) * xi),
        ],
        axis=-1,
    )
    dNw = np.stack(
        [
            c * (6 * xi**2 - 6 * xi - p) / L,
            c * (3 * xi**2 - (4 + p) * xi + (1 + p / 2)),
            c * (-6 * xi**2 + 6 * xi + p) / L,
            c * (3 * xi**2 - (2 - p) * xi - p / 2),
        ],
        axis=-1,
    )
    Npsi = np.stack(
        [
            c * 6 * (xi**2 - xi) / L,
            c * (3 * xi**2 - (4 + p) * xi + 1 + p),
            -c * 6 * (xi**2 - xi) / L,
            c * (3 * xi**2 - (2 - p) * xi),
        ],
        axis=-1,
    )
    dNpsi = np.stack(
        [
            c * 6 * (2 * xi - 1) / L**2,
            c * (6 * xi - (4 + p)) / L,
            -c * 6 * (2 * xi - 1) / L**2,
            c * (6 * xi - (2 - p)) / L,
        ],
        axis=-1,
    )
    return Nw, dNw, Npsi, dNpsi


def _bending_matrices(length_m, young_pa, shear_pa, second_moment_m4, shear_area_m2, density, area_m2, rotary=True):
    """Stiffness and consistent mass (ne, 4, 4) of one bending plane in (w, psi, w, psi)."""
    L = length_m
    EI = young_pa * second_moment_m4
    GAs = shear_pa * shear_area_m2
    phi = 12.0 * EI / (GAs * L**2)
    Nw, dNw, Npsi, dNpsi = _bending_shape_functions(L, phi)
    wq = (_WXI[None, :] * L[:, None])  # quadrature weights in metres
    gamma = dNw - Npsi  # shear strain per unit dof
    k = np.einsum("eg,egi,egj->eij", wq * EI[:, None], dNpsi, dNpsi) + np.einsum(
        "eg,egi,egj->eij", wq * GAs[:, None], gamma, gamma
    )
    m = np.einsum("eg,egi,egj->eij", wq * (density * area_m2)[:, None], Nw, Nw)
    if rotary:
        m = m + np.einsum("eg,egi,egj->eij", wq * (density * second_moment_m4)[:, None], Npsi, Npsi)
    return k, m


def timoshenko_beam_matrices(
    length_m,
    young_pa,
    shear_pa,
    density_kg_per_m3,
    area_m2,
    second_moment_y_m4,
    second_moment_z_m4,
    torsion_constant_m4,
    shear_area_y_m2,
    shear_area_z_m2,
    polar_moment_m4=None,
    lumped=False,
    rotary_inertia=True,
):
    """Stiffness and mass of 3D Timoshenko beams along x, shape (ne, 12, 12).

    Every argument is a scalar or an (ne,) array. ``polar_moment_m4`` is the
    polar second moment used for the torsional inertia ``rho * I_p`` (default
    ``I_y + I_z``, i.e. rotation about the centroid; the shear-centre offset of
    an asymmetric section is neglected). ``shear_area_y_m2`` carries shear in
    the x-y (lateral) plane, ``shear_area_z_m2`` in the x-z (vertical) plane.

    Dof order per element: node 1 ``(u, v, w, tx, ty, tz)``, node 2 likewise.
    ``lumped=True`` gives the diagonal lumped mass: half the element's mass on
    each node in the three translations and half of its rotary inertia
    ``rho I L / 2`` on each rotation (so rotary inertia is kept).
    """
    arrays = np.broadcast_arrays(
        np.atleast_1d(np.asarray(length_m, float)),
        young_pa,
        shear_pa,
        density_kg_per_m3,
        area_m2,
        second_moment_y_m4,
        second_moment_z_m4,
        torsion_constant_m4,
        shear_area_y_m2,
        shear_area_z_m2,
        np.nan if polar_moment_m4 is None else polar_moment_m4,
    )
    L, E, G, rho, A, Iy, Iz, J, Asy, Asz, Ip = (np.asarray(a, float) for a in arrays)
    if polar_moment_m4 is None:
        Ip = Iy + Iz  # rotation about the centroid
    ne = L.size
    K = np.zeros((ne, 12, 12))
    Mm = np.zeros((ne, 12, 12))
    bar = np.array([[1.0, -1.0], [-1.0, 1.0]])
    cons = np.array([[2.0, 1.0], [1.0, 2.0]]) / 6.0
    # Axial (u) and torsion (theta_x): linear two-node elements.
    for dofs, stiff, inertia in (((0, 6), E * A, rho * A), ((3, 9), G * J, rho * Ip)):
        idx = np.ix_(range(ne), dofs, dofs)
        K[idx] = (stiff / L)[:, None, None] * bar
        Mm[idx] = (inertia * L)[:, None, None] * cons
    # Bending x-y plane: (v, theta_z) with theta_z = +dv/dx, uses I_z.
    k, m = _bending_matrices(L, E, G, Iz, Asy, rho, A, rotary_inertia)
    dofs = (1, 5, 7, 11)
    K[np.ix_(range(ne), dofs, dofs)] = k
    Mm[np.ix_(range(ne), dofs, dofs)] = m
    # Bending x-z plane: (w, theta_y) with theta_y = -dw/dx, uses I_y.
    k, m = _bending_matrices(L, E, G, Iy, Asz, rho, A, rotary_inertia)
    sign = np.array([1.0, -1.0, 1.0, -1.0])
    T = np.outer(sign, sign)
    dofs = (2, 4, 8, 10)
    K[np.ix_(range(ne), dofs, dofs)] = k * T
    Mm[np.ix_(range(ne), dofs, dofs)] = m * T
    if lumped:
        Mm = np.zeros((ne, 12, 12))
        half_mass = 0.5 * rho * A * L
        diag = np.stack(
            [
                half_mass,
                half_mass,
                half_mass,
                0.5 * rho * Ip * L,
                0.5 * rho * Iy * L if rotary_inertia else 0 * L,
                0.5 * rho * Iz * L if rotary_inertia else 0 * L,
            ],
            axis=-1,
        )
        diag = np.concatenate([diag, diag], axis=-1)
        Mm[:, range(12), range(12)] = diag
    return K, Mm


def offset_operator(offset_m: np.ndarray) -> np.ndarray:
    """Rigid-link operator: displacement of points offset from their nodes.

    For a point at ``r = (dx, dy, dz)`` (m) from a node, rigidly attached to
    it (small rotations), the point's displacement is ``u + theta x r``::

        u_p = u + dz*theta_y - dy*theta_z
        v_p = v + dx*theta_z - dz*theta_x
        w_p = w + dy*theta_x - dx*theta_y

    So on the railhead top (dz = +h_top) ``u_head = u + h_top * theta_y`` and on
    the foot (dz = -e_foot) ``u_foot = u - e_foot * theta_y``.

    Returns an array of shape (np, 3, 6): point displacement (x, y, z) per
    nodal dof.
    """
    r = np.atleast_2d(np.asarray(offset_m, float))
    dx, dy, dz = r[:, 0], r[:, 1], r[:, 2]
    T = np.zeros((r.shape[0], 3, 6))
    T[:, 0, 0] = T[:, 1, 1] = T[:, 2, 2] = 1.0
    T[:, 0, 4] = dz
    T[:, 0, 5] = -dy
    T[:, 1, 5] = dx
    T[:, 1, 3] = -dz
    T[:, 2, 3] = dy
    T[:, 2, 4] = -dx
    return T


def spring_matrices(direction: np.ndarray, offset_a_m: np.ndarray, offset_b_m: np.ndarray):
    """Coefficient rows (ns, 12) of discrete springs between two offset points.

    A spring acting along global ``direction`` (0 x, 1 y, 2 z) between point A
    (offset ``offset_a_m`` from node a) and point B (offset from node b) has
    elongation ``delta = d_A - d_B`` with ``d = a_row . q`` over the 12 dofs
    ``(node a dofs, node b dofs)``. Its stiffness matrix is ``k a_row^T a_row``
    (and likewise its damping). Returns ``a_row``.
    """
    direction = np.asarray(direction, int)
    Ta = offset_operator(offset_a_m)
    Tb = offset_operator(offset_b_m)
    ns = direction.size
    rows = np.zeros((ns, 12))
    rows[:, :6] = Ta[np.arange(ns), direction]
    rows[:, 6:] = -Tb[np.arange(ns), direction]
    return rows


def rigid_body_mass(mass_kg, inertia_kg_m2) -> np.ndarray:
    """Diagonal 6x6 mass of rigid bodies (point masses with rotary inertia) on their node.

    ``inertia_kg_m2`` is (nb, 3): principal moments about x, y, z through the
    node (the body's centre of mass). Returns (nb, 6, 6).
    """
    m = np.atleast_1d(np.asarray(mass_kg, float))
    J = np.atleast_2d(np.asarray(inertia_kg_m2, float))
    out = np.zeros((m.size, 6, 6))
    for i in range(3):
        out[:, i, i] = m
        out[:, 3 + i, 3 + i] = J[:, i]
    return out


def warping_torsion_matrices(length_m, shear_pa, torsion_constant_m4, young_pa, warping_constant_m6, density_kg_per_m3, polar_moment_m4, lumped=False):
    """Torsion with restrained warping (Vlasov), shape (ne, 4, 4).

    Dofs ``(theta_1, theta_1', theta_2, theta_2')``: the twist (rad) and its
    rate along x (rad/m, which sets the warping of the section). Cubic Hermite
    interpolation of the twist; the strain energy is
    ``1/2 int (G J theta'^2 + E Gamma theta''^2) dx`` and the kinetic energy
    ``1/2 int rho I_p theta_dot^2 dx`` (warping inertia ``rho Gamma theta_dot'^2``
    is included too; it is small). The matrices are the classical Hermite
    integrals (the same as a beam's bending stiffness, geometric stiffness
    and consistent mass, e.g. Przemieniecki 1968). ``lumped=True`` puts half
    the torsional inertia on each twist dof and none on the rates.
    """
    L = np.atleast_1d(np.asarray(length_m, float))
    L, G, J, E, Gam, rho, Ip = np.broadcast_arrays(L, shear_pa, torsion_constant_m4, young_pa, warping_constant_m6, density_kg_per_m3, polar_moment_m4)
    l1, l2 = L[:, None, None], (L**2)[:, None, None]
    # int N'^T N' dx (the "geometric stiffness" pattern), times 30 L.
    geo = np.array([[36, 3, -36, 3], [3, 4, -3, -1], [-36, -3, 36, -3], [3, -1, -3, 4]], float)
    pow_geo = np.array([[0, 1, 0, 1], [1, 2, 1, 2], [0, 1, 0, 1], [1, 2, 1, 2]])
    # int N''^T N'' dx (bending pattern) times L^3.
    bend = np.array([[12, 6, -12, 6], [6, 4, -6, 2], [-12, -6, 12, -6], [6, 2, -6, 4]], float)
    # int N^T N dx (consistent mass pattern) times 420 / L.
    mass = np.array([[156, 22, 54, -13], [22, 4, 13, -3], [54, 13, 156, -22], [-13, -3, -22, 4]], float)
    Lp = L[:, None, None] ** pow_geo[None]  # L^(number of rate dofs in the pair)
    K = (G * J)[:, None, None] * geo * Lp / (30.0 * l1) + (E * Gam)[:, None, None] * bend * Lp / (l1 * l2)
    if lumped:
        M = np.zeros_like(K)
        M[:, 0, 0] = M[:, 2, 2] = 0.5 * rho * Ip * L
    else:
        M = (rho * Ip)[:, None, None] * mass * Lp * l1 / 420.0 + (rho * Gam)[:, None, None] * geo * Lp / (30.0 * l1)
    return K, M
