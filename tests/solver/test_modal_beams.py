"""Modal analysis of textbook structures built from the FE core, against closed forms."""

from __future__ import annotations

import numpy as np
import pytest
import scipy.linalg as sla

from railcorr.fe import textbook as tb
from railcorr.solvers.modal import RIGID_BODY_HZ, _sliced_modes, solve_modes, sturm_count
from conftest import STEEL, beam_structure, rectangle_section

E, RHO, G = STEEL.young_modulus_pa, STEEL.density_kg_per_m3, STEEL.shear_modulus_pa


def frequencies(structure, fmax_hz):
    K, M, _, _ = structure.assemble()
    vals, vecs, _ = solve_modes(K, M, fmax_hz)
    f = np.sqrt(np.clip(vals, 0, None)) / (2 * np.pi)
    return f[f > RIGID_BODY_HZ], K, M, vecs


def keep_only(structure, nodes, local_dofs):
    structure.fix(nodes, [d for d in range(6) if d not in local_dofs])


def test_free_free_rod_longitudinal_modes():
    L, ne = 1.6, 160
    s, nodes, _ = beam_structure(L, ne, rectangle_section(0.03, 0.03))
    keep_only(s, nodes, [0])
    f, *_ = frequencies(s, 9000.0)
    ref = tb.rod_hz(np.arange(1, 6), L, E, RHO)
    # Linear bar elements with consistent mass overestimate by (k h)^2 / 24:
    # for n = 5, h = 10 mm that is 1.0e-3 relative; 2e-3 bounds it.
    np.testing.assert_allclose(f[:5], ref, rtol=2e-3)
    assert np.all(f[:5] >= ref)  # consistent mass: upper bounds (Rayleigh-Ritz)


def vertical_plane(structure, nodes):
    keep_only(structure, nodes, [2, 4])


def test_simply_supported_and_free_free_euler_bernoulli_beam():
    # Slender: L / r = 1400, so shear and rotary inertia lower mode n by
    # about (n pi r / L)^2 (1 + E / kappa G) / 2 < 3e-4 (n <= 5) and the
    # Euler-Bernoulli formula is the reference to 1e-3.
    L, ne = 4.0, 40
    sec = rectangle_section(0.01, 0.01)
    s, nodes, _ = beam_structure(L, ne, sec)
    vertical_plane(s, nodes)
    s.fix([nodes[0], nodes[-1]], [2])
    f, *_ = frequencies(s, 500.0)
    ref = tb.euler_bernoulli_hz(np.pi * np.arange(1, 6), L, E, sec.second_moment_y_m4, RHO, sec.area_m2)
    # Cubic Hermite elements converge as h^4: with 8 elements per half-wave
    # (mode 5) the discretisation error is ~1e-5.
    np.testing.assert_allclose(f[:5], ref, rtol=1e-3)

    s, nodes, _ = beam_structure(L, ne, sec)
    vertical_plane(s, nodes)
    f, *_ = frequencies(s, 500.0)
    ref = tb.euler_bernoulli_hz(tb.free_free_beta_l(4), L, E, sec.second_moment_y_m4, RHO, sec.area_m2)
    np.testing.assert_allclose(f[:4], ref, rtol=1e-3)


def test_simply_supported_timoshenko_beam_deep_section():
    # L/h = 5: shear and rotary inertia lower mode 1 by ~10 % and mode 4 by
    # ~45 % relative to Euler-Bernoulli, so this checks both effects.
    L, ne = 1.0, 80
    sec = rectangle_section(0.1, 0.2)
    s, nodes, _ = beam_structure(L, ne, sec)
    vertical_plane(s, nodes)
    s.fix([nodes[0], nodes[-1]], [2])
    f, *_ = frequencies(s, 20000.0)
    n = np.arange(1, 5)
    ref = tb.timoshenko_ss_hz(n, L, E, G, RHO, sec.area_m2, sec.second_moment_y_m4, sec.shear_area_z_m2)
    eb = tb.euler_bernoulli_hz(np.pi * n, L, E, sec.second_moment_y_m4, RHO, sec.area_m2)
    assert np.all(ref < 0.95 * eb)
    # The interdependent-interpolation element is exact statically but keeps
    # the shear strain constant along each element, so its frequency error
    # falls as h^2 when shear matters (test below): with 20 elements per
    # half-wave (mode 4) it is ~4e-4; 1e-3.
    np.testing.assert_allclose(f[:4], ref, rtol=1e-3)


def test_mesh_convergence_of_the_timoshenko_beam():
    L = 1.0
    sec = rectangle_section(0.1, 0.2)
    ref = tb.timoshenko_ss_hz(3, L, E, G, RHO, sec.area_m2, sec.second_moment_y_m4, sec.shear_area_z_m2)
    errors = []
    for ne in (4, 8, 16, 32):
        s, nodes, _ = beam_structure(L, ne, sec)
        vertical_plane(s, nodes)
        s.fix([nodes[0], nodes[-1]], [2])
        f, *_ = frequencies(s, 20000.0)
        errors.append(abs(f[2] - ref) / ref)
    errors = np.array(errors)
    assert np.all(np.diff(errors) < 0)  # monotone convergence
    # With shear deformation the element's constant shear strain makes the
    # error fall as h^2 (a factor 4 per halving; measured 4.01), and faster
    # (h^4) in the slender limit: ask for at least 3.5.
    assert np.all(errors[:-1] / errors[1:] > 3.5)
    assert errors[-1] < 2e-3


def test_beam_on_winkler_foundation_cut_on_and_dispersion():
    L, ne = 6.0, 120
    sec = rectangle_section(0.02, 0.02)
    kf = 2.0e5  # N/m per m of beam: cut-on 40 Hz, comparable to the bending term of modes 5-7
    s, nodes, x = beam_structure(L, ne, sec)
    vertical_plane(s, nodes)
    h = L / ne
    weights = np.full(nodes.size, h)
    weights[[0, -1]] = h / 2  # trapezoid rule: exact total stiffness kf L
    s.add_springs(nodes, np.zeros(3), -1, np.zeros(3), 2, kf * weights)
    f, *_ = frequencies(s, 300.0)
    cut_on = np.sqrt(kf / (RHO * sec.area_m2)) / (2 * np.pi)
    # Free-free beam on a foundation: the uniform translation is a mode at the
    # cut-on frequency. Nodal springs on the trapezoid rule give the exact
    # total stiffness; the consistent mass adds a small end-moment coupling
    # (its w-theta terms do not cancel at the free ends), measured 1.4e-6: 1e-5.
    assert f[0] == pytest.approx(cut_on, rel=1e-5)

    s, nodes, x = beam_structure(L, ne, sec)
    vertical_plane(s, nodes)
    s.fix([nodes[0], nodes[-1]], [2])
    s.add_springs(nodes, np.zeros(3), -1, np.zeros(3), 2, kf * weights)
    f, *_ = frequencies(s, 600.0)
    n = np.arange(1, 8)
    ref = tb.winkler_ss_hz(n, L, E, sec.second_moment_y_m4, RHO, sec.area_m2, kf)
    # The reference is Euler-Bernoulli; the FE beam also has shear and rotary
    # inertia, which lower the bending term of mode n by about
    # (n pi r / L)^2 (1 + E / kappa G) / 2 = 9e-4 at n = 7 (measured 7e-4);
    # the discrete springs add < 1e-4. So 1.5e-3.
    np.testing.assert_allclose(f[:7], ref, rtol=1.5e-3)
    assert np.all(f[:7] > cut_on)  # no mode below cut-on


def free_3d_beam(ne=150):
    s, nodes, _ = beam_structure(3.0, ne, rectangle_section(0.04, 0.06))
    K, M, _, _ = s.assemble()
    return K, M


def test_spectrum_slicing_finds_exactly_the_dense_spectrum():
    K, M = free_3d_beam()
    lam_max = (2 * np.pi * 8000.0) ** 2
    dense = sla.eigh(K.toarray(), M.toarray(), eigvals_only=True)
    dense = dense[dense <= lam_max]
    # Few modes per slice forces many slices, boundaries and the
    # duplicate removal; the free-free beam has 6 rigid-body modes.
    vals, vecs, check = _sliced_modes(K, M, lam_max, modes_per_slice=20, progress=None)
    assert check["slices"] > 3
    assert vals.size == dense.size == check["sturm"]
    elastic = dense > (2 * np.pi * RIGID_BODY_HZ) ** 2
    np.testing.assert_allclose(vals[elastic], dense[elastic], rtol=1e-8)
    # Mass-orthonormal shapes: phi^T M phi = I.
    gram = vecs.T @ (M @ vecs)
    np.testing.assert_allclose(gram, np.eye(vals.size), atol=1e-8)


def test_sturm_count_equals_dense_count():
    K, M = free_3d_beam(60)
    dense = sla.eigh(K.toarray(), M.toarray(), eigvals_only=True)
    for f in (50.0, 1000.0, 5000.0):
        lam = (2 * np.pi * f) ** 2
        assert sturm_count(K, M, lam) == np.sum(dense < lam)


def test_lateral_plane_timoshenko_and_free_free_torsion():
    # The x-y plane (v, theta_z) uses I_z and the lateral shear area: a beam
    # 0.2 m wide and 0.1 m deep bends laterally like the vertical test beam.
    L, ne = 1.0, 80
    sec = rectangle_section(0.2, 0.1)
    s, nodes, _ = beam_structure(L, ne, sec)
    keep_only(s, nodes, [1, 5])
    s.fix([nodes[0], nodes[-1]], [1])
    f, *_ = frequencies(s, 20000.0)
    ref = tb.timoshenko_ss_hz(np.arange(1, 5), L, E, G, RHO, sec.area_m2, sec.second_moment_z_m4, sec.shear_area_y_m2)
    np.testing.assert_allclose(f[:4], ref, rtol=1e-3)  # as the vertical-plane test
    # Torsion: linear elements, free-free, f_n = n c_T / 2L with
    # c_T = sqrt(G J / (rho I_p)), I_p = I_y + I_z; consistent-mass linear
    # elements overestimate by (k h)^2 / 24 = 1.03e-3 at n = 4: 1.5e-3.
    s, nodes, _ = beam_structure(L, ne, sec)
    keep_only(s, nodes, [3])
    f, *_ = frequencies(s, 20000.0)
    c_t = np.sqrt(G * sec.torsion_constant_m4 / (RHO * (sec.second_moment_y_m4 + sec.second_moment_z_m4)))
    n = np.arange(1, 5)
    np.testing.assert_allclose(f[:4], n * c_t / (2 * L), rtol=1.5e-3)
    assert np.all(f[:4] >= n * c_t / (2 * L))


def test_torsion_with_restrained_warping_simply_supported():
    # Vlasov torsion, twist held at both ends, warping free there (theta'' = 0):
    # theta = sin(k x), k = n pi / L, and
    # omega^2 = (G J k^2 + E Gamma k^4) / (rho I_p + rho Gamma k^2)
    # (Gere 1954; Timoshenko & Gere, Theory of Elastic Stability, ch. 5).
    from railcorr.fe.assembly import Structure

    L, ne = 2.0, 40
    sec = rectangle_section(0.1, 0.1)
    sec.warping_constant_m6 = 1.17e-8  # the 54E1 value, so warping dominates at short wavelengths
    sec.torsion_constant_m4 = 1.87e-6
    x = np.linspace(0.0, L, ne + 1)
    s = Structure()
    xyz = np.column_stack([x, 0 * x, 0 * x])
    nodes = s.add_nodes(xyz)
    rates = s.add_nodes(xyz)
    s.add_beams(nodes[:-1], nodes[1:], sec, STEEL, warping_a=rates[:-1], warping_b=rates[1:])
    keep_only(s, nodes, [3])
    s.fix(rates, [1, 2, 3, 4, 5])
    s.fix([nodes[0], nodes[-1]], [3])
    f, *_ = frequencies(s, 30000.0)
    n = np.arange(1, 6)
    k = n * np.pi / L
    ip = sec.second_moment_y_m4 + sec.second_moment_z_m4
    gj, eg = G * sec.torsion_constant_m4, E * sec.warping_constant_m6
    ref = np.sqrt((gj * k**2 + eg * k**4) / (RHO * ip + RHO * sec.warping_constant_m6 * k**2)) / (2 * np.pi)
    # Cubic Hermite twist: h^4 convergence, 8 elements per half-wave at n = 5
    # gives ~1e-4; 1e-3. Warping must matter here: at n = 5 it raises the
    # frequency by about 40 % over Saint-Venant.
    np.testing.assert_allclose(f[:5], ref, rtol=1e-3)
    assert ref[-1] > 1.3 * np.sqrt(gj / (RHO * ip)) * k[-1] / (2 * np.pi)


def test_coupled_flexural_torsional_modes_of_a_monosymmetric_beam():
    # Simply supported (v = theta = 0, free warping) beam whose shear centre
    # lies e below the centroid (54E1-like constants). With v_s = V sin kx,
    # theta = Theta sin kx (Vlasov; Gere & Lin, J. Franklin Inst. 266, 1958):
    #   K = [[EI_z k^4, 0], [0, GJ k^2 + E Gamma k^4]] on (v_s, theta),
    #   M = [[rho A + rho I_z k^2, -rho A e], [-rho A e, rho I_c + rho A e^2 + rho Gamma k^2]],
    # I_c the polar moment about the centroid; the lateral rotary inertia
    # rho I_z k^2 and warping inertia rho Gamma k^2 are the FE's too.
    from railcorr.fe.assembly import BeamSection, Structure

    A, Iy, Iz, J, Gam, e = 6.977e-3, 2.338e-5, 4.192e-6, 1.87e-6, 1.17e-8, 0.0293
    sec = BeamSection(A, Iy, Iz, J, 1e3 * A, 1e3 * A, 0.08, 0.075, 0.14, warping_constant_m6=Gam, shear_centre_z_m=-e)
    L, ne = 4.0, 80
    x = np.linspace(0.0, L, ne + 1)
    s = Structure()
    xyz = np.column_stack([x, 0 * x, 0 * x])
    nodes = s.add_nodes(xyz)
    rates = s.add_nodes(xyz)
    s.add_beams(nodes[:-1], nodes[1:], sec, STEEL, warping_a=rates[:-1], warping_b=rates[1:])
    keep_only(s, nodes, [1, 3, 5])
    s.fix(rates, [1, 2, 3, 4, 5])
    s.fix([nodes[0], nodes[-1]], [1, 3])
    f, *_ = frequencies(s, 3000.0)
    ref = []
    for n in range(1, 12):
        k = n * np.pi / L
        Km = np.diag([E * Iz * k**4, G * J * k**2 + E * Gam * k**4])
        Mm = RHO * np.array([[A + Iz * k**2, -A * e], [-A * e, Iy + Iz + A * e**2 + Gam * k**2]])
        ref.extend(np.sqrt(sla.eigh(Km, Mm, eigvals_only=True)) / (2 * np.pi))
    ref = np.sort(ref)[:8]
    # The lowest eight modes (both branches; up to n = 6 lateral): cubic
    # elements, 13+ elements per half-wave, error below 1e-4; 1e-3. The coupling must
    # matter: the same beam with e = 0 has modes up to ~4 % away.
    np.testing.assert_allclose(f[: ref.size], ref, rtol=1e-3)
    uncoupled = []
    for n in range(1, 12):
        k = n * np.pi / L
        uncoupled.append(np.sqrt(E * Iz * k**4 / (RHO * (A + Iz * k**2))) / (2 * np.pi))
        uncoupled.append(np.sqrt((G * J * k**2 + E * Gam * k**4) / (RHO * (Iy + Iz + Gam * k**2))) / (2 * np.pi))
    uncoupled = np.sort(uncoupled)[:8]
    assert np.max(np.abs(ref / uncoupled - 1)) > 0.02
