"""Figures and numbers of docs/solid.md: the "rigid" foot column of a solid 54E1 rail seat.

Run: ``.venv/bin/python docs/make_solid.py`` (about 5 min on 2 cores);
``--rig`` instead prints the free rig-rail modes, solid against beam (about 5 min).
Writes docs/img/solid_*.png and prints the table of docs/solid.md.
"""

from __future__ import annotations

import os
import time
from pathlib import Path

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

import matplotlib  # noqa: E402

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

import scipy.linalg as sla  # noqa: E402
import scipy.sparse.linalg as spla  # noqa: E402

from railcorr.fe.assembly import Material, Structure  # noqa: E402
from railcorr.fe.sections import load_profile, rig_rail_section  # noqa: E402
from railcorr.fe.solid_mesh import extrude, polygon_quads  # noqa: E402
from railcorr.models.rail_seat import rigid_column_stiffness  # noqa: E402

IMG = Path(__file__).parent / "img"
PAPER_N_PER_M = 100e6  # paper sec. 3: equivalent spring of the rigid column


def section_figure():
    pts = np.asarray(load_profile("54E1")["points_yz_m"])
    sec = polygon_quads(pts, 3e-3)
    fig, ax = plt.subplots(figsize=(4, 5))
    for q in sec.quads:
        c = sec.nodes_yz_m[np.r_[q, q[0]]] * 1e3
        ax.plot(c[:, 0], c[:, 1], "k-", lw=0.3)
    ax.set_aspect("equal")
    ax.set_xlabel("y (mm)")
    ax.set_ylabel("z (mm)")
    ax.set_title(f"54E1, gmsh quads, 3 mm: {len(sec.quads)} cells")
    fig.tight_layout()
    fig.savefig(IMG / "solid_section_mesh.png", dpi=150)


def main():
    IMG.mkdir(exist_ok=True)
    section_figure()
    rows = []
    cases = [
        dict(section_edge_m=8e-3, fine_dx_m=10e-3, coarse_dx_m=40e-3, length_m=0.6),
        dict(section_edge_m=8e-3, fine_dx_m=5e-3, coarse_dx_m=20e-3, length_m=0.6),
        dict(section_edge_m=8e-3, fine_dx_m=2.5e-3, coarse_dx_m=20e-3, length_m=0.6),
        dict(section_edge_m=5e-3, fine_dx_m=5e-3, coarse_dx_m=20e-3, length_m=0.6),
        dict(section_edge_m=8e-3, fine_dx_m=5e-3, coarse_dx_m=20e-3, length_m=0.3),
        dict(section_edge_m=8e-3, fine_dx_m=5e-3, coarse_dx_m=20e-3, length_m=1.2),
        dict(section_edge_m=8e-3, fine_dx_m=5e-3, coarse_dx_m=20e-3, length_m=0.6, poisson_ratio=0.0),
        dict(section_edge_m=8e-3, fine_dx_m=10e-3, coarse_dx_m=40e-3, length_m=0.6, column_points=4),
        dict(section_edge_m=8e-3, fine_dx_m=5e-3, coarse_dx_m=20e-3, length_m=0.6, column_points=4),
        dict(section_edge_m=5e-3, fine_dx_m=5e-3, coarse_dx_m=20e-3, length_m=0.6, column_points=4),
        dict(section_edge_m=5e-3, fine_dx_m=2.5e-3, coarse_dx_m=20e-3, length_m=0.6, column_points=4),
    ]
    results = []
    for kw in cases:
        t = time.time()
        r = rigid_column_stiffness(**kw)
        results.append((kw, r))
        rows.append(
            f"| {kw.get('column_points', 'line')} | {kw['section_edge_m']*1e3:.0f} | {kw['fine_dx_m']*1e3:.1f} | {kw['length_m']:.1f} | {kw.get('poisson_ratio', 0.3):.1f} | "
            f"{r.dof_count} | {r.end_displacement_m*1e9:.1f} | {r.beam_end_displacement_m*1e9:.1f} | "
            f"{r.column_stiffness_n_per_m/1e6:.0f} | {r.column_stiffness_n_per_m/PAPER_N_PER_M:.0f} | {time.time()-t:.0f} |"
        )
        print(rows[-1], flush=True)
    print("| column | section edge (mm) | dx at column (mm) | L (m) | nu | dofs | u_end solid (nm) | u_end beam (nm) | k_col (MN/m) | k_col / 100 MN/m | time (s) |")
    print("\n".join(rows))
    # Displacement along the rail for the reference mesh.
    kw, r = results[1]
    x = (r.x_stations_m - r.length_m / 2) * 1e3
    fig, ax = plt.subplots(figsize=(6, 3.5))
    ax.plot(x, r.head_u_m * 1e9, "-", label="solid: head crown")
    ax.plot(x, r.foot_u_m * 1e9, "-", label="solid: foot bottom, centre line")
    beam = r.force_n * np.abs(r.x_stations_m - r.length_m / 2) / (210e9 * r.area_m2)
    ax.plot(x, beam * 1e9, "k--", label="beam, rigid column")
    ax.set_xlabel("x - x_column (mm)")
    ax.set_ylabel("axial displacement u (nm)")
    ax.set_title("54E1, one foot column fixed, F = 1 kN at each end (+x)")
    ax.legend(fontsize=8)
    ax.grid(alpha=0.3)
    fig.tight_layout()
    fig.savefig(IMG / "solid_column_displacement.png", dpi=150)
    # Stiffness against dx at the column.
    sel = [(kw, r) for kw, r in results if kw["section_edge_m"] == 8e-3 and kw["length_m"] == 0.6 and "poisson_ratio" not in kw and "column_points" not in kw]
    pts4 = [(kw, r) for kw, r in results if kw.get("column_points") == 4 and kw["section_edge_m"] == 5e-3]
    fig, ax = plt.subplots(figsize=(5, 3.5))
    ax.semilogx([kw["fine_dx_m"] * 1e3 for kw, _ in sel], [r.column_stiffness_n_per_m / 1e6 for _, r in sel], "o-", label="solid, whole foot line (8 mm section)")
    ax.semilogx([kw["fine_dx_m"] * 1e3 for kw, _ in pts4], [r.column_stiffness_n_per_m / 1e6 for _, r in pts4], "s-", label="solid, 4 foot nodes (5 mm section)")
    ax.axhline(PAPER_N_PER_M / 1e6, color="r", ls="--", label="paper's equivalent spring (100 MN/m)")
    ax.set_xlabel("element length along x at the column (mm)")
    ax.set_ylabel("k_col (MN/m)")
    ax.set_yscale("log")
    ax.legend(fontsize=8)
    ax.grid(alpha=0.3, which="both")
    fig.tight_layout()
    fig.savefig(IMG / "solid_column_stiffness.png", dpi=150)


# Free 1.6 m rig rail, solid against beam (``--rig``; about 5 min, 164k dofs).
def rig_modes(edge_m=3e-3, dx_m=10e-3, length_m=1.6, count=60):
    """Lowest ``count`` free modes (Hz) and x, y, z kinetic-energy fractions of the solid rig rail."""
    t = time.time()
    sec = polygon_quads(load_profile("rig_rail")["points_yz_m"], edge_m)
    mesh = extrude(sec, np.linspace(0, length_m, int(round(length_m / dx_m)) + 1))
    K, M = mesh.assemble(210e9, 0.3, 7850.0)
    shift = -(2 * np.pi * 10.0) ** 2  # below the rigid-body modes: K - s M is SPD
    vals, vecs = spla.eigsh(K, k=count, M=M, sigma=shift, which="LM")
    f = np.sqrt(np.clip(vals, 0, None)) / (2 * np.pi)
    mv = M @ vecs
    e = vecs * mv
    frac = np.array([e[c::3].sum(0) for c in range(3)]) / e.sum(0)
    keep = f > 1.0
    print("solid rig rail:", mesh.dof_count, "dofs", round(time.time() - t), "s")
    return f[keep], frac[:, keep]

def rig_beam_modes(length_m=1.6, n=160):
    s = Structure()
    x = np.linspace(0, length_m, n + 1)
    nodes = s.add_nodes(np.column_stack([x, 0 * x, 0 * x]))
    s.add_beams(nodes[:-1], nodes[1:], rig_rail_section(), Material(210e9, 0.3, 7850.0))
    K, M, _, free = s.assemble()
    v, vec = sla.eigh(K.toarray(), M.toarray())
    f = np.sqrt(np.clip(v, 0, None)) / (2 * np.pi)
    e = vec * (M @ vec)
    loc = free % 6
    frac = np.array([e[loc == c].sum(0) for c in range(6)]) / e.sum(0)
    keep = f > 1.0
    return f[keep], frac[:, keep]



def rig_comparison():
    fs, qs = rig_modes()
    fb, qb = rig_beam_modes()
    for name, c in (("longitudinal", 0), ("vertical", 2)):
        print(name, "solid", np.round(fs[qs[c] > 0.6][:8]), "beam", np.round(fb[qb[c] > 0.6][:8]))


def _run(spec: dict):
    from railcorr.schema import parse_study
    from railcorr.studies import run_study

    t = time.perf_counter()
    res = run_study(parse_study(spec))
    return res, time.perf_counter() - t


def studies(out_path: Path = Path(__file__).parent / "solid_studies.json"):
    """Beam vs solid: track modal (types I, II, 100 MN/m) and rig hammer x (types 1-5).

    Writes the numbers of the docs/solid.md tables to ``solid_studies.json``
    (longitudinal-family modes of the track below 2.5 kHz; driving-point
    peaks of the rig's x hammer test to 10 kHz with their families).
    """
    import json

    rows = json.loads(out_path.read_text()) if out_path.exists() else {}
    track_cases = {
        "type-I": "type-I",
        "type-II": "type-II",
        "100 MN/m": {"stiffness_n_per_m": 1.0e8, "damping_ns_per_m": 0.0},
    }
    for label, lon in track_cases.items():
        for fid in ("beam", "solid"):
            key = f"track {label} {fid}"
            if key in rows:
                continue
            res, wall = _run({"kind": "modal", "model": {"preset": "paper-track", "longitudinal": lon, "fidelity": fid}, "fmax_hz": 2500.0})
            modes = res.summary["modes"]
            rows[key] = dict(
                wall_s=round(wall, 1),
                longitudinal_hz=[m["frequency_hz"] for m in modes if m["family"] == "longitudinal"],
                family_counts=res.summary["family_counts"],
                model=res.summary["model"].get("solid"),
            )
            out_path.write_text(json.dumps(rows, indent=1))
            print(key, rows[key]["wall_s"], rows[key]["longitudinal_hz"][:12], flush=True)
    for c in (1, 2, 3, 4, 5):
        for fid in ("beam", "solid"):
            key = f"rig {c} {fid}"
            if key in rows:
                continue
            res, wall = _run({"kind": "hammer", "model": {"preset": "paper-rig", "constraint": c, "fidelity": fid}, "direction": "x", "fmax_hz": 10000.0})
            rows[key] = dict(
                wall_s=round(wall, 1),
                peaks=[(p["frequency_hz"], p["family"]) for p in res.summary["peaks"]],
                family_counts=res.summary["family_counts"],
                model=res.summary["model"].get("solid"),
            )
            out_path.write_text(json.dumps(rows, indent=1))
            print(key, rows[key]["wall_s"], rows[key]["peaks"][:10], flush=True)


if __name__ == "__main__":
    import sys

    if "--rig" in sys.argv:
        rig_comparison()
    elif "--studies" in sys.argv:
        studies()
    else:
        main()
