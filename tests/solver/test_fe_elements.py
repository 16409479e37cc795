"""Element matrices: limits, rigid-body invariance, mass totals, offsets and springs."""

from __future__ import annotations

import numpy as np
import pytest

from railcorr.fe.elements import offset_operator, spring_matrices, timoshenko_beam_matrices

E, G, RHO = 210e9, 210e9 / 2.6, 7850.0
A, IY, IZ, J = 6e-3, 2e-5, 4e-6, 2e-6


def element(L=0.5, shear_area=1e6, **kw):
    K, M = timoshenko_beam_matrices(L, E, G, RHO, A, IY, IZ, J, shear_area, shear_area, **kw)
    return K[0], M[0]


def rigid_modes(L):
    """Six rigid-body motions of a 2-node element along x (columns)."""
    R = np.zeros((12, 6))
    for node, x in ((0, 0.0), (1, L)):
        T = offset_operator([[x, 0.0, 0.0]])[0]  # point at x from the origin node
        R[6 * node : 6 * node + 3, :] = T
        R[6 * node + 3 : 6 * node + 6, 3:] = np.eye(3)
    return R


def test_euler_bernoulli_limit_equals_hermite_stiffness():
    L = 0.4
    K, _ = element(L, shear_area=1e9 * A)  # phi ~ 1e-9: no shear deformation
    EI = E * IY
    ref = EI / L**3 * np.array([[12, 6 * L, -12, 6 * L], [6 * L, 4 * L**2, -6 * L, 2 * L**2], [-12, -6 * L, 12, -6 * L], [6 * L, 2 * L**2, -6 * L, 4 * L**2]])
    # x-z plane dofs (w, theta_y) with theta_y = -dw/dx: flip the rotation signs.
    T = np.diag([1, -1, 1, -1])
    got = K[np.ix_([2, 4, 8, 10], [2, 4, 8, 10])]
    np.testing.assert_allclose(got, T @ ref @ T, rtol=1e-6, atol=1e-6 * EI / L**3)
    assert K[0, 0] == pytest.approx(E * A / L)
    assert K[3, 3] == pytest.approx(G * J / L)


def test_timoshenko_stiffness_matches_closed_form():
    # Przemieniecki (1968) eq. 5.115: k = EI / ((1+phi) L^3) [12, 6L, (4+phi) L^2, (2-phi) L^2 ...].
    L, As = 0.2, 0.4 * A
    K, _ = element(L, shear_area=As)
    EI = E * IZ
    phi = 12 * EI / (G * As * L**2)
    ref = EI / ((1 + phi) * L**3) * np.array(
        [[12, 6 * L, -12, 6 * L], [6 * L, (4 + phi) * L**2, -6 * L, (2 - phi) * L**2], [-12, -6 * L, 12, -6 * L], [6 * L, (2 - phi) * L**2, -6 * L, (4 + phi) * L**2]]
    )
    got = K[np.ix_([1, 5, 7, 11], [1, 5, 7, 11])]
    np.testing.assert_allclose(got, ref, rtol=1e-10, atol=1e-10 * EI / L**3)


@pytest.mark.parametrize("lumped", [False, True])
def test_rigid_body_motion_is_strain_free_and_carries_the_element_mass(lumped):
    L = 0.3
    K, M = element(L, shear_area=0.5 * A, lumped=lumped)
    R = rigid_modes(L)
    np.testing.assert_allclose(K @ R, 0.0, atol=1e-6 * np.abs(K).max())
    mass = RHO * A * L
    for d in range(3):
        assert R[:, d] @ M @ R[:, d] == pytest.approx(mass, rel=1e-12)
    eig = np.linalg.eigvalsh(K)
    assert np.sum(np.abs(eig) < 1e-8 * eig.max()) == 6
    assert np.all(np.linalg.eigvalsh(M) > 0) or lumped


def test_rotary_inertia_of_the_consistent_mass():
    # Uniform rotation theta_y = 1 with w = -theta_y x: kinetic energy is the
    # rotary part rho I_y L plus the translational part of w, rho A L^3 / 3
    # (about node 1).
    L = 0.3
    _, M = element(L, shear_area=1e9 * A)
    q = np.zeros(12)
    q[4] = q[10] = 1.0
    q[8] = -L  # w2 = -theta_y * L
    assert q @ M @ q == pytest.approx(RHO * IY * L + RHO * A * L**3 / 3, rel=1e-9)


def test_offset_operator_sign_conventions():
    h = 0.0839
    T = offset_operator([[0.0, 0.0, h]])[0]
    q = np.zeros(6)
    q[4] = 1e-3  # theta_y
    # A positive rotation about y moves a point above the axis towards +x.
    assert (T @ q)[0] == pytest.approx(h * 1e-3)
    q[:] = 0
    q[3] = 1e-3  # theta_x moves a point above the axis towards -y
    assert (T @ q)[1] == pytest.approx(-h * 1e-3)


def test_spring_between_offset_points_resists_only_its_direction():
    # Longitudinal spring from the foot of node a (75 mm below its axis) to node b.
    rows = spring_matrices(np.array([0]), [[0.0, 0.0, -0.075]], [[0.0, 0.0, 0.0]])
    k = 1e8 * np.outer(rows[0], rows[0])
    q = np.zeros(12)
    q[0] = q[6] = 1e-3  # both ends translate together in x: no elongation
    assert q @ k @ q == pytest.approx(0.0, abs=1e-12)
    q[:] = 0
    q[2] = 1e-3  # vertical motion: a longitudinal spring does not see it
    assert q @ k @ q == pytest.approx(0.0, abs=1e-12)
    q[:] = 0
    q[4] = 1e-3  # rotation of node a: the foot moves by -0.075 * theta_y in x
    assert q @ k @ q == pytest.approx(1e8 * (0.075e-3) ** 2, rel=1e-12)


def test_rigid_body_on_offset_springs_bounce_and_pitch():
    # A rigid body (mass m, pitch inertia J) on two vertical springs k at
    # x = +-a: bounce omega^2 = 2k/m and pitch omega^2 = 2 k a^2 / J exactly
    # (two-dof textbook system, decoupled by symmetry).
    from railcorr.fe.assembly import Structure
    from railcorr.solvers.modal import solve_modes

    m, J, k, a = 150.0, 1.3, 5e7, 0.1
    s = Structure()
    node = s.add_nodes([[0.0, 0.0, 0.0]])
    s.add_rigid_bodies(node, m, (0.0, J, 0.0))
    s.fix(node, [0, 1, 3, 5])
    s.add_springs(np.repeat(node, 2), [[-a, 0, 0], [a, 0, 0]], -1, np.zeros(3), 2, k)
    K, M, C, free = s.assemble()
    vals, _, _ = solve_modes(K, M, 1e4)
    np.testing.assert_allclose(np.sort(vals), np.sort([2 * k / m, 2 * k * a**2 / J]), rtol=1e-12)


def test_point_mass_on_spring_and_damper_matrix():
    from railcorr.fe.assembly import Structure

    s = Structure()
    node = s.add_nodes([[0.0, 0.0, 0.0]])
    s.add_point_masses(node, 2.0)
    s.fix(node, [1, 2, 3, 4, 5])
    s.add_springs(node, np.zeros(3), -1, np.zeros(3), 0, 8.0e4, 30.0)
    K, M, C, free = s.assemble(rayleigh_alpha_per_s=2.0)
    assert K.toarray()[0, 0] == 8.0e4
    assert M.toarray()[0, 0] == 2.0
    assert C.toarray()[0, 0] == pytest.approx(30.0 + 2.0 * 2.0)  # damper + alpha M
