"""Solid (hex8) model of one rail seat: the longitudinal stiffness of a "rigid" foot column.

Question (physics brief sec. 2, "Rigid on a beam is not rigid on a solid";
paper sec. 3): a degraded fastening is modelled in the paper's solid model
by fixing one column of rail-foot nodes longitudinally, and for the modal
analysis the paper replaces it by equivalent 100 MN/m springs. In beam
fidelity the same constraint locks the beam's foot point rigidly. This
module measures the finite stiffness such a column really has once the foot
and web may deform around it.

Model (SI units; x along the rail, z up from the foot bottom, y lateral):

* a straight piece of the section (54E1 by default) from ``x = 0`` to
  ``length_m``, the column at ``x0 = length_m / 2``; x stations graded:
  ``fine_dx_m`` within ``fine_half_width_m`` of the column, ``coarse_dx_m``
  beyond (the paper uses 5 mm and 20 mm);
* the column: the foot-bottom nodes of the station at ``x0`` (one line
  across the whole foot width), ``u = 0``;
* the seat otherwise slides freely along x: every foot-bottom node has
  ``w = 0`` (a rigid, frictionless vertical support, which suppresses
  bending so that only the axial path is measured) and one foot-bottom
  node per station near ``y = 0`` has ``v = 0`` (no lateral rigid motion);
* load: a longitudinal traction uniform over both end sections, ``+x`` at
  both ends, resultant ``F`` each (the column carries ``2 F``).

With plane sections far from the column, each end moves by
``u_end = u_col + F (L/2) / (E A)``; the beam model with a rigid column and
the same vertical support gives ``u_col = 0``. The column's equivalent
stiffness is therefore ``k_col = 2 F / (u_end - F L / (2 E A))`` (N/m),
``u_end`` the work-conjugate (area-weighted) mean axial displacement of the
end faces.

Caveat, stated in docs/solid.md: a displacement constraint on one line of
nodes of a 3D solid is a line support, whose local compliance grows like
``log(1 / h)`` as the mesh size ``h`` along x shrinks (the 2D Flamant
solution); the "rigid column" of a solid model therefore has a
mesh-dependent, finite stiffness.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.sparse.linalg as spla

from ..fe.sections import load_profile
from ..fe.solid_mesh import SolidMesh, extrude, polygon_quads


@dataclass(frozen=True)
class RailSeatResult:
    """Result of :func:`rigid_column_stiffness` (SI)."""

    column_stiffness_n_per_m: float  # equivalent longitudinal stiffness of the "rigid" column, N/m
    end_displacement_m: float  # mean axial displacement of the end faces under F each, m
    beam_end_displacement_m: float  # the beam model's F L / (2 E A), m
    force_n: float  # F applied at each end, N
    area_m2: float  # area of the meshed section, m^2
    dof_count: int
    element_count: int
    fine_dx_m: float
    section_edge_m: float
    length_m: float
    x_stations_m: np.ndarray | None = None  # station x (m)
    head_u_m: np.ndarray | None = None  # axial displacement of the head-crown node per station, m
    foot_u_m: np.ndarray | None = None  # axial displacement of the foot-bottom centre node per station, m


def graded_stations(length_m: float, fine_dx_m: float, coarse_dx_m: float, fine_half_width_m: float) -> np.ndarray:
    """x stations (m) from 0 to ``length_m``, ``fine_dx_m`` near the middle, ``coarse_dx_m`` outside."""
    x0 = length_m / 2
    nf = max(1, int(round(fine_half_width_m / fine_dx_m)))
    fine = x0 + fine_dx_m * np.arange(-nf, nf + 1)
    outer = length_m - fine[-1]
    nc = max(1, int(np.ceil(outer / coarse_dx_m)))
    right = fine[-1] + np.linspace(0.0, outer, nc + 1)[1:]
    left = 2 * x0 - right[::-1]
    return np.concatenate([left, fine, right])


def section_node_weights(mesh_section) -> np.ndarray:
    """Consistent nodal areas (m^2) of a quad section mesh: the integral of each bilinear shape function.

    A uniform traction ``t`` (Pa) over the section gives the nodal forces
    ``t * weights`` (N); the same weights over the section area give the
    work-conjugate mean of a nodal field. 2x2 Gauss, exact for bilinear quads.
    """
    xy = mesh_section.nodes_yz_m[mesh_section.quads]  # (nq, 4, 2)
    corners = np.array([[-1, -1], [1, -1], [1, 1], [-1, 1]], float)
    w = np.zeros(len(mesh_section.nodes_yz_m))
    g = 1 / np.sqrt(3)
    for xi, eta in corners * g:
        n = 0.25 * (1 + corners[:, 0] * xi) * (1 + corners[:, 1] * eta)
        dn = 0.25 * np.column_stack([corners[:, 0] * (1 + corners[:, 1] * eta), corners[:, 1] * (1 + corners[:, 0] * xi)])
        jac = np.einsum("ak,eaj->ekj", dn, xy)
        det = np.abs(np.linalg.det(jac))
        np.add.at(w, mesh_section.quads.ravel(), (det[:, None] * n[None, :]).ravel())
    return w


def solve_spd(k, f, rtol: float = 1.0e-10) -> np.ndarray:
    """Solve the SPD system ``k u = f`` by Jacobi-preconditioned CG (relative residual ``rtol``).

    On the extruded rail meshes CG needs a few thousand iterations but is
    2-5 times faster and far leaner than a sparse LU (whose fill grows with
    the section's node count); a sparse LU is the fallback if CG stalls.
    """
    k = k.tocsr()
    inv_diag = 1.0 / k.diagonal()
    precond = spla.LinearOperator(k.shape, matvec=lambda v: inv_diag * v)
    u, info = spla.cg(k, f, M=precond, rtol=rtol, maxiter=50 * int(np.sqrt(k.shape[0])) + 1000)
    if info != 0:
        u = spla.splu(k.tocsc()).solve(f)
    return u


def rigid_column_stiffness(
    profile: str = "54E1",
    length_m: float = 0.6,
    section_edge_m: float = 4.0e-3,
    fine_dx_m: float = 5.0e-3,
    coarse_dx_m: float = 20.0e-3,
    fine_half_width_m: float = 0.05,
    young_pa: float = 210e9,
    poisson_ratio: float = 0.3,
    force_n: float = 1.0e3,
    fix_whole_section: bool = False,
    column_points: int | None = None,
) -> RailSeatResult:
    """Equivalent stiffness (N/m) of a longitudinally fixed foot column (model in the module docstring).

    ``fix_whole_section=True`` fixes ``u`` on every node of the column
    station instead (plane-section constraint, the beam's assumption): the
    solid must then reproduce the beam's ``u_end`` and the stiffness is
    infinite up to round-off (a check of the model). ``column_points=n``
    fixes only the ``n`` foot-bottom nodes of the column station nearest to
    ``n`` equally spaced lateral positions (the paper's fastening has 4
    spring rows across the foot, paper sec. 2.1 / Fig. 3c) instead of the
    whole line: point supports, whose stiffness falls without bound as the
    mesh is refined.
    """
    section = polygon_quads(load_profile(profile)["points_yz_m"], section_edge_m)
    x = graded_stations(length_m, fine_dx_m, coarse_dx_m, fine_half_width_m)
    mesh: SolidMesh = extrude(section, x)
    K, _ = mesh.assemble(young_pa, poisson_ratio, 7850.0)
    ns = len(section.nodes_yz_m)
    column_layer = int(np.argmin(np.abs(x - length_m / 2)))
    foot = mesh.node_sets["foot_bottom"]
    bottom_section = mesh.node_sets["foot_bottom_layer_0"]
    centre = bottom_section[np.argmin(np.abs(section.nodes_yz_m[bottom_section, 0]))]
    centre_line = centre + ns * np.arange(len(x))
    column = mesh.node_sets[f"foot_bottom_layer_{column_layer}"]
    if column_points is not None:
        yc = mesh.nodes_xyz_m[column, 1]
        targets = yc.min() + (np.arange(column_points) + 0.5) / column_points * (yc.max() - yc.min())
        column = column[np.unique([np.argmin(np.abs(yc - t)) for t in targets])]
    fixed = np.unique(
        np.concatenate(
            [
                mesh.dofs(foot, 2),
                mesh.dofs(centre_line, 1),
                mesh.dofs(np.arange(ns) + column_layer * ns if fix_whole_section else column, 0),
            ]
        )
    )
    weights = section_node_weights(section)
    area = weights.sum()
    f = np.zeros(mesh.dof_count)
    for end in ("end_min_x", "end_max_x"):
        f[mesh.dofs(mesh.node_sets[end], 0)] += force_n * weights / area
    free = np.setdiff1d(np.arange(mesh.dof_count), fixed)
    u = np.zeros(mesh.dof_count)
    u[free] = solve_spd(K[free][:, free], f[free])
    u_end = 0.5 * sum(weights @ u[mesh.dofs(mesh.node_sets[end], 0)] / area for end in ("end_min_x", "end_max_x"))
    beam = force_n * length_m / (2 * young_pa * area)
    return RailSeatResult(
        column_stiffness_n_per_m=float(2 * force_n / (u_end - beam)),
        end_displacement_m=float(u_end),
        beam_end_displacement_m=float(beam),
        force_n=force_n,
        area_m2=float(area),
        dof_count=mesh.dof_count,
        element_count=len(mesh.hexes),
        fine_dx_m=fine_dx_m,
        section_edge_m=section_edge_m,
        length_m=length_m,
        x_stations_m=x,
        head_u_m=u[mesh.dofs(mesh.node_sets["head_top"].reshape(len(x), -1)[:, 0], 0)],
        foot_u_m=u[mesh.dofs(centre_line, 0)],
    )
