"""The presets: geometry, mass, operators, and modal physics checked against simple estimates."""

from __future__ import annotations

import numpy as np
import pytest

from railcorr.fe.model import FAMILY_NAMES
from railcorr.models import build_model
from railcorr.schema import ModalStudy, RigModel, TrackModel
from railcorr.solvers.modal import modal_analysis

E, RHO = 210e9, 7850.0
C_BAR = np.sqrt(E / RHO)  # longitudinal bar wave speed, m/s


@pytest.fixture(scope="module")
def track():
    return build_model(TrackModel(longitudinal="type-II"))


def longitudinal(result):
    return np.array([f for f, fam in zip(result.frequency_hz, result.families) if fam == "longitudinal"])


def test_track_geometry_mesh_and_positions(track):
    assert track.name == "paper-track"
    assert track.rail_x_range_m == pytest.approx((0.0, 20.54))
    x = track.rail_node_x_m
    h = np.diff(x)
    mid = 0.5 * (x[1:] + x[:-1])
    lo, hi = track.fine_zone_m
    fine = (mid > lo) & (mid < hi)
    assert h[fine].max() <= 0.01 + 1e-12
    assert h.max() <= 0.05 + 1e-12
    pos = track.positions_m
    assert pos.size == 20
    assert pos[1] - track.origin_x_m == pytest.approx(0.6)  # paper 2.2: position 2 is 0.6 m from O
    assert lo <= track.origin_x_m and pos[-1] <= hi
    assert track.origin_x_m + 1.2 <= hi  # the default 1.2 m run stays in the fine zone
    # O sits at a mid-span: 0.07 m overhang + (j + 1/2) 0.6 m.
    assert ((track.origin_x_m - 0.07) / 0.6 - 0.5) == pytest.approx(round((track.origin_x_m - 0.07) / 0.6 - 0.5), abs=1e-9)
    assert track.info["dof_count"] == track.n == track.K.shape[0] == track.M.shape[0] == track.C.shape[0]
    assert set(np.unique(track.dof_family)) == {0, 1, 2, 3, 4}


@pytest.mark.parametrize("spans", [4, 10, 34, 120])
def test_track_positions_fit_any_span_count(spans):
    model = build_model(TrackModel(span_count=spans))
    lo, hi = model.rail_x_range_m
    assert lo < model.origin_x_m < model.positions_m[0]
    assert model.positions_m[-1] <= hi
    assert model.readout_operator("z").shape == (20, model.n)
    if spans >= 34:
        assert model.positions_m[1] - model.origin_x_m == pytest.approx(0.6)


def test_track_rail_mass_and_symmetry(track):
    # A uniform axial translation of the rail carries exactly the rail mass
    # rho A L = 54.77 kg/m x 20.54 m (the consistent bar mass rows sum to it).
    r = np.zeros(track.n)
    r[track.rail_dof_index[:, 0]] = 1.0
    assert r @ (track.M @ r) == pytest.approx(RHO * 69.77e-4 * 20.54, rel=1e-10)
    for mat in (track.K, track.M, track.C):
        assert abs(mat - mat.T).max() <= 1e-9 * abs(mat).max()


@pytest.mark.parametrize(
    "lon, k_per_fastening, c_per_fastening",
    [("type-II", 125e6, 5e3), ("type-I", 1.5e3, 0.0), ("degraded", 100e6, 0.0), ("nominal", 300e6, 0.0), ({"stiffness_n_per_m": 4e7, "damping_ns_per_m": 2e3}, 4e7, 2e3)],
)
def test_fastening_values_are_per_fastening(lon, k_per_fastening, c_per_fastening):
    # A uniform axial rail translation stretches every longitudinal spring by
    # the same amount (theta_y = 0, so the foot offset drops out): the
    # quadratic forms give the sum over the 35 fastenings exactly.
    model = build_model(TrackModel(longitudinal=lon))
    r = np.zeros(model.n)
    r[model.rail_dof_index[:, 0]] = 1.0
    # abs: the rail's own axial terms (EA/h ~ 1.5e11 N/m per element) cancel
    # in r^T K r only to round-off, ~1e-16 x 1e11 x 2000 entries ~ 0.02 N/m.
    assert r @ (model.K @ r) == pytest.approx(35 * k_per_fastening, rel=1e-9, abs=1.0)
    assert r @ (model.C @ r) == pytest.approx(35 * c_per_fastening, rel=1e-9, abs=1e-9)
    # Uniform vertical rail translation with the sleepers still: the 12 pad
    # springs of each fastening add up to the pad stiffness and damping.
    r[:] = 0.0
    r[model.rail_dof_index[:, 2]] = 1.0
    assert r @ (model.K @ r) == pytest.approx(35 * 1.3e9, rel=1e-9, abs=1.0)
    assert r @ (model.C @ r) == pytest.approx(35 * 4.5e4, rel=1e-9)


def test_mass_matrix_does_not_couple_energy_families(track):
    # The kinetic-energy split per family is exact only if M has no blocks
    # between families (railcorr.fe.model); check it on the assembled model.
    fam = track.dof_family
    M = track.M.tocoo()
    cross = fam[M.row] != fam[M.col]
    assert np.abs(M.data[cross]).max(initial=0.0) == 0.0


def test_displacement_operator_offsets_and_interpolation(track):
    i = 500
    x0, x1 = track.rail_node_x_m[i], track.rail_node_x_m[i + 1]
    u, ty = track.rail_dof_index[i, 0], track.rail_dof_index[i, 4]
    h_top = 0.159 - 0.0751
    D = track.displacement_operator(x0, "x", "head_top").toarray()[0]
    assert D[u] == pytest.approx(1.0)
    assert D[ty] == pytest.approx(h_top)  # u_head = u + h_top theta_y
    F = track.displacement_operator(x0, "x", "foot").toarray()[0]
    assert F[ty] == pytest.approx(-0.0751)
    # Half-way along an element: linear interpolation of u.
    Dm = track.displacement_operator(0.5 * (x0 + x1), "x", "axis").toarray()[0]
    assert Dm[u] == pytest.approx(0.5)
    assert Dm[track.rail_dof_index[i + 1, 0]] == pytest.approx(0.5)
    # Vertical: the Hermite shape functions reproduce a rigid translation
    # (weights sum to 1) and the transpose is a consistent nodal load.
    Dz = track.displacement_operator(x0 + 0.3 * (x1 - x0), "z").toarray()[0]
    w_dofs = track.rail_dof_index[[i, i + 1], 2]
    assert Dz[w_dofs].sum() == pytest.approx(1.0)
    assert track.readout_operator("y").shape == (20, track.n)
    with pytest.raises(ValueError):
        track.displacement_operator(25.0, "x")


def test_track_modes_type_ii(track):
    result = modal_analysis(track, 700.0)
    assert result.count_check["ok"]
    gram = result.shapes.T @ (track.M @ result.shapes)
    np.testing.assert_allclose(gram, np.eye(gram.shape[0]), atol=1e-8)
    np.testing.assert_allclose(result.energy_fractions.sum(axis=1), 1.0, atol=1e-12)
    assert np.all(np.diff(result.frequency_hz) >= 0)
    # Lowest track mode: rail + sleeper mass per sleeper on the ballast,
    # sqrt(k_b / (m_s + rho A s)) / 2 pi = 117.6 Hz (the pad is 13 x stiffer,
    # so it barely lowers it: a 4 % band).
    est = np.sqrt(1.0e8 / (150.0 + 54.77 * 0.6)) / (2 * np.pi)
    assert result.frequency_hz[0] == pytest.approx(est, rel=0.04)
    # Lowest longitudinal mode: the rail as a bar on its longitudinal springs
    # (125 MN/m per 0.6 m): cut-on sqrt(k / (rho A s)) / 2 pi = 310 Hz. The
    # springs act at the foot, which couples bending and lowers it slightly: 3 %.
    cut_on = np.sqrt(125e6 / (RHO * 69.77e-4 * 0.6)) / (2 * np.pi)
    lon = longitudinal(result)
    assert lon[0] == pytest.approx(cut_on, rel=0.03)
    assert lon[0] >= 0.95 * cut_on


def test_track_constraint_variants_shift_the_compression_modes():
    first = {}
    for lon in ("type-I", "degraded", "nominal", "type-III"):
        # 700 Hz holds the first five free-bar modes (n x 126 Hz); type III is
        # checked over the whole 2 kHz range of the paper's modal analysis.
        fmax = 2000.0 if lon == "type-III" else 700.0
        res = modal_analysis(build_model(TrackModel(longitudinal=lon)), fmax)
        assert res.count_check["ok"]
        first[lon] = longitudinal(res)
        if lon == "type-I":
            # 1.5 kN/m per fastening is nearly free: a 20.54 m bar, n c / 2L
            # (the sliding mode at ~1 Hz comes first). The foot-offset springs
            # and pads perturb by < 0.5 %.
            free = first[lon][first[lon] > 10.0][:5]
            np.testing.assert_allclose(free, np.arange(1, 6) * C_BAR / (2 * 20.54), rtol=5e-3)
    # More longitudinal restraint, higher first compression mode; type III
    # (the whole seat rigid) suppresses every longitudinal mode below fmax.
    assert first["type-I"][0] < first["degraded"][0] < first["nominal"][0]
    assert first["type-III"].size == 0
    # Degraded: one rigid column, 100 MN/m per fastening: cut-on estimate.
    est = np.sqrt(1.0e8 / (RHO * 69.77e-4 * 0.6)) / (2 * np.pi)
    assert first["degraded"][0] == pytest.approx(est, rel=0.05)


def test_rig_layout():
    rig = build_model(RigModel())
    assert rig.name == "paper-rig"
    assert rig.rail_x_range_m == pytest.approx((0.0, 1.6))
    np.testing.assert_allclose(rig.positions_m[:9], 0.2 * np.arange(9))
    assert rig.positions_m[9] == pytest.approx(0.9)
    np.testing.assert_allclose(rig.info["constraint_positions_m"], 0.1 + 0.2 * np.arange(8))
    assert np.diff(rig.rail_node_x_m).max() <= 0.005 + 1e-12


@pytest.mark.parametrize("ctype, count, values", [(3, 8, (25e6, 37e6, 120e6)), (1, 2, (3e2, 5e3, 2e4))])
def test_rig_constraint_values_per_fastening(ctype, count, values):
    # Uniform rail translation in x, y or z with the I-beam still stretches
    # every constraint spring equally: exact sums (types 1 and 3).
    rig = build_model(RigModel(constraint=ctype))
    for dof, k in zip((0, 1, 2), values):
        r = np.zeros(rig.n)
        r[rig.rail_dof_index[:, dof]] = 1.0
        assert r @ (rig.K @ r) == pytest.approx(count * k, rel=1e-9, abs=1e-2)


def test_free_rig_rail_longitudinal_modes_follow_the_bar_formula():
    rig = build_model(RigModel(constraint=1))
    res = modal_analysis(rig, 10000.0)
    assert res.count_check["ok"]
    lon = longitudinal(res)
    compression = lon[lon > 100.0]
    # Paper 4.1.1: the free scaled rail's compression modes are n c / 2L. The
    # 0.3 kN/m styrofoam and 5 mm elements shift them by < 1e-3 (h^2 error of
    # linear bar elements, (k h)^2/24 = 1e-3 at n = 6).
    n = np.arange(1, compression.size + 1)
    np.testing.assert_allclose(compression, n * C_BAR / (2 * 1.6), rtol=2e-3)
    assert compression.size == 6  # 6 x 1616 Hz < 10 kHz < 7 x 1616 Hz
    # Their railhead x-shapes at accelerometers 1-9 (x = 0 ... 1.6 m) are the
    # free-bar shapes cos(n pi x / L): MAC > 0.99 (the foot offset adds a
    # small bending part, the head point moves by u + h theta_y).
    x_pos = rig.positions_m[:9]
    read = rig.readout_operator("x")[:9]
    lon_idx = [i for i, (f, fam) in enumerate(zip(res.frequency_hz, res.families)) if fam == "longitudinal" and f > 100.0]
    for order, i in enumerate(lon_idx, start=1):
        shape = read @ res.shapes[:, i]
        ref = np.cos(order * np.pi * x_pos / 1.6)
        mac = (shape @ ref) ** 2 / ((shape @ shape) * (ref @ ref))
        assert mac > 0.99


def test_free_rig_rail_vertical_bending_modes():
    from railcorr.fe import textbook as tb

    rig = build_model(RigModel(constraint=1))
    res = modal_analysis(rig, 3000.0)
    sec = rig.info["rail_section"]
    vertical = np.array([f for f, fam in zip(res.frequency_hz, res.families) if fam == "vertical"])
    bending = vertical[vertical > 50.0]  # below: the rail bouncing and pitching on the blocks
    bl = tb.free_free_beta_l(6)
    eb = tb.euler_bernoulli_hz(bl, 1.6, E, sec["second_moment_y_m4"], RHO, sec["area_m2"])
    # First-order Rayleigh-Timoshenko correction of a free-free beam:
    # f ~ f_EB [1 - (beta r)^2 (1 + E / (kappa G)) / 2], r^2 = I / A; it is
    # 1-5 % for modes 2-5 here and its own error is second order (< 0.3 %).
    r2 = sec["second_moment_y_m4"] / sec["area_m2"]
    kappa = sec["shear_area_z_m2"] / sec["area_m2"]
    corrected = eb * (1 - (bl / 1.6) ** 2 * r2 * (1 + 2 * 1.3 / kappa) / 2)
    np.testing.assert_allclose(bending[1:5], corrected[1:5], rtol=1.5e-2)
    # Mode 1 has its antinodes at the rail ends, right over the styrofoam
    # blocks, which raise it (by ~6 %, estimate in docs/parameters.md).
    assert corrected[0] < bending[0] < 1.1 * corrected[0]


def test_rig_constraint_types_order_the_compression_modes():
    first = {}
    counts = {}
    for c in (1, 2, 3, 4, 5):
        res = modal_analysis(build_model(RigModel(constraint=c)), 10000.0)
        assert res.count_check["ok"]
        lon = longitudinal(res)
        first[c] = lon[lon > 100.0][0] if np.any(lon > 100.0) else np.inf
        counts[c] = res.family_counts()
    # Stiffer longitudinal restraint, higher first longitudinal mode (for
    # type 1 the first one above 100 Hz is the free rail's c / 2L, not a
    # support mode); the rigid type 5 leaves none below 10 kHz (paper 4.1.3).
    assert first[2] < first[3] < first[4]
    assert first[1] == pytest.approx(C_BAR / (2 * 1.6), rel=2e-3)
    assert counts[5]["longitudinal"] == 0
    # Type 3: 8 x 25 MN/m on the 1.6 m rail: bar-on-springs cut-on estimate,
    # sqrt(8 k / m_rail) / 2 pi; the foot offset lowers it (within 10 %).
    rig = build_model(RigModel(constraint=3))
    m_rail = rig.info["rail_section"]["area_m2"] * RHO * 1.6
    assert first[3] == pytest.approx(np.sqrt(8 * 25e6 / m_rail) / (2 * np.pi), rel=0.1)


def test_modal_study_result_layout():
    from railcorr.studies import run_study

    study = ModalStudy(model=RigModel(constraint=3), fmax_hz=6000.0)
    result = run_study(study)
    s = result.summary
    assert s["mode_count"] == len(s["modes"]) == sum(s["family_counts"].values())
    assert set(s["modes"][0]["energy_fractions"]) == set(FAMILY_NAMES)
    assert s["model"]["dof_count"] > 0
    item = result.item("modes")
    assert item.type == "modes"
    nm = s["mode_count"]
    assert item.arrays["shapes"].shape == (nm, 10, 3)
    assert item.arrays["energy_fractions"].shape == (nm, 5)
    assert item.meta["energy_components"] == list(FAMILY_NAMES)
    assert len(item.meta["families"]) == nm


def test_graded_mesh_keeps_required_points_and_element_limits():
    from railcorr.models.mesh import graded_nodes

    required = [0.07, 0.14, 1.234, 2.5]
    x = graded_nodes(0.0, 3.0, required, [(0.0, 3.0, 0.1), (1.0, 2.0, 0.01)])
    for r in required:
        assert np.min(np.abs(x - r)) < 1e-12  # every required point is a node
    h = np.diff(x)
    mid = 0.5 * (x[1:] + x[:-1])
    assert np.all(h > 0)
    assert h[(mid > 1.0) & (mid < 2.0)].max() <= 0.01 + 1e-12
    assert h.max() <= 0.1 + 1e-12
    assert x[0] == 0.0 and x[-1] == 3.0
