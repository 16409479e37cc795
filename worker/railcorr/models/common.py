"""Pieces shared by the model presets: the rail beam and the FEModel wrap-up."""

from __future__ import annotations

import numpy as np

from ..fe.assembly import BeamSection, Material, Structure
from ..fe.elements import DOF_PER_NODE
from ..fe.model import FEModel

#: Kinetic-energy family of each local rail dof (u, v, w, tx, ty, tz):
#: u -> longitudinal, v and theta_z -> lateral, w and theta_y -> vertical,
#: theta_x -> torsion (railcorr.fe.model docstring).
RAIL_DOF_FAMILY = np.array([0, 2, 1, 3, 1, 2])
OTHER_FAMILY = 4


def add_rail(structure: Structure, x_m: np.ndarray, section: BeamSection, material: Material, z_m: float = 0.0, warping: bool = False) -> np.ndarray:
    """Rail nodes at ``x_m`` on the neutral axis (y = 0, z = ``z_m``) joined by beams.

    ``warping=True`` (and a section with a warping constant) gives each node a
    companion node whose dof 0 is the twist rate theta_x' (rad/m), for Vlasov
    torsion; the companions' other dofs are fixed and their ids are listed in
    ``structure.meta["twist_rate_nodes"]`` (kinetic-energy family: torsion).
    """
    xyz = np.column_stack([x_m, np.zeros_like(x_m), np.full_like(x_m, z_m)])
    nodes = structure.add_nodes(xyz)
    if warping and section.warping_constant_m6 > 0:
        rates = structure.add_nodes(xyz)
        structure.fix(rates, [1, 2, 3, 4, 5])
        structure.meta.setdefault("twist_rate_nodes", []).extend(int(n) for n in rates)
        structure.add_beams(nodes[:-1], nodes[1:], section, material, warping_a=rates[:-1], warping_b=rates[1:])
    else:
        structure.add_beams(nodes[:-1], nodes[1:], section, material)
    return nodes


def finish_model(
    name: str,
    structure: Structure,
    rail_nodes: np.ndarray,
    rail_x_m: np.ndarray,
    section: BeamSection,
    loss_factor: float,
    positions_m: np.ndarray,
    fine_zone_m: tuple[float, float],
    origin_x_m: float,
    info: dict,
) -> FEModel:
    """Assemble and wrap a structure as an :class:`FEModel`."""
    K, M, C, free = structure.assemble()
    ndof = structure.node_count * DOF_PER_NODE
    family_all = np.full(ndof, OTHER_FAMILY)
    rail_global = rail_nodes[:, None] * DOF_PER_NODE + np.arange(DOF_PER_NODE)
    family_all[rail_global] = RAIL_DOF_FAMILY[None, :]
    rates = np.asarray(structure.meta.get("twist_rate_nodes", []), int)
    family_all[rates * DOF_PER_NODE] = 3  # twist rate: torsion
    index = -np.ones(ndof, int)
    index[free] = np.arange(free.size)
    info = dict(info)
    info.update(
        dof_count=int(free.size),
        node_count=int(structure.node_count),
        rail_element_count=int(rail_nodes.size - 1),
        rail_element_length_min_m=float(np.diff(rail_x_m).min()),
        rail_element_length_max_m=float(np.diff(rail_x_m).max()),
        rail_section=section.as_dict(),
        positions_m=[float(p) for p in positions_m],
        origin_x_m=float(origin_x_m),
        fine_zone_m=[float(fine_zone_m[0]), float(fine_zone_m[1])],
        rail_torsion="Vlasov (warping restrained)" if rates.size else "Saint-Venant",
    )
    return FEModel(
        name=name,
        K=K,
        M=M,
        C=C,
        loss_factor=float(loss_factor),
        dof_family=family_all[free],
        positions_m=np.asarray(positions_m, float),
        rail_node_x_m=np.asarray(rail_x_m, float),
        rail_dof_index=index[rail_global],
        rail_offsets_m={"head_top": section.top_m, "foot": -section.bottom_m, "axis": 0.0},
        fine_zone_m=(float(fine_zone_m[0]), float(fine_zone_m[1])),
        origin_x_m=float(origin_x_m),
        info=info,
    )
