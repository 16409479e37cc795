"""Cross-section properties from a profile polygon (sectionproperties).

The profile polygons are package data (``railcorr/data/*.json``) in metres,
``y`` lateral and ``z`` vertical. The properties come from the
`sectionproperties <https://sectionproperties.readthedocs.io>`_ library: a
triangular FE mesh of the section, geometric integrals (area, centroid,
second moments) and the 2D Saint-Venant warping solution, which gives the
torsion constant J and the shear areas (Timoshenko shear coefficients, with
the Poisson's ratio entering through the material).

sectionproperties works in the polygon's own units; this module scales the
polygon to millimetres before meshing (well-conditioned numbers) and returns
SI values.

Rail presets (:func:`rail_54e1_section`) use the EN 13674-1 nominal area and
second moments, with J and the shear areas of the polygon: the nominal
values are the standard's, the polygon is only an approximation of the
drawing (within 2 %, see the tests), so the nominal values drive the
dominant (axial and bending) stiffness and mass, and the polygon supplies
what the standard does not list. The rig rail and the I-beam use their
polygon values throughout.
"""

from __future__ import annotations

import json
from dataclasses import asdict, dataclass
from functools import lru_cache
from importlib import resources

import numpy as np

from .assembly import BeamSection


@dataclass(frozen=True)
class SectionProperties:
    """Properties of a polygon section (SI). z measured as in the polygon.

    ``second_moment_y_m4``: about the horizontal centroidal axis (vertical
    bending); ``second_moment_z_m4``: about the vertical centroidal axis;
    ``shear_area_y_m2`` / ``shear_area_z_m2``: effective shear areas for
    lateral / vertical shear (kappa * A); ``torsion_constant_m4``: J;
    ``warping_constant_m6``: Gamma about the shear centre, whose height is
    ``shear_centre_z_m``.
    """

    area_m2: float
    centroid_y_m: float
    centroid_z_m: float
    second_moment_y_m4: float
    second_moment_z_m4: float
    product_moment_yz_m4: float
    torsion_constant_m4: float
    shear_area_y_m2: float
    shear_area_z_m2: float
    warping_constant_m6: float
    shear_centre_z_m: float
    z_min_m: float
    z_max_m: float
    width_at_bottom_m: float

    def as_dict(self) -> dict:
        return {k: float(v) for k, v in asdict(self).items()}


def polygon_properties(points_yz_m, poisson_ratio: float = 0.3, mesh_fraction: float = 5.0e-3, warping: bool = True) -> SectionProperties:
    """Section properties of a simple polygon ``points_yz_m`` ((n, 2), m).

    ``mesh_fraction`` is the largest triangle area as a fraction of the
    section area (5e-3: a few hundred quadratic triangles; on the 54E1
    polygon J changes by 0.1 % from 5e-3 to 2e-3 while the solve is ten
    times faster). ``warping=False`` skips the Saint-Venant solve
    (J and shear areas are then NaN).
    """
    from sectionproperties.analysis.section import Section
    from sectionproperties.pre.geometry import Geometry
    from sectionproperties.pre.pre import Material
    from shapely.geometry import Polygon

    pts = np.asarray(points_yz_m, float) * 1000.0  # mm
    poly = Polygon(pts)
    if not poly.is_valid:
        raise ValueError("profile polygon is not a valid simple polygon")
    material = Material("unit", elastic_modulus=1.0, poissons_ratio=poisson_ratio, yield_strength=1.0, density=1.0, color="w")
    geom = Geometry(poly, material=material)
    geom.create_mesh(mesh_sizes=[mesh_fraction * poly.area])
    sec = Section(geom)
    sec.calculate_geometric_properties()
    if warping:
        sec.calculate_warping_properties()
    area = sec.get_ea()
    cy, cz = sec.get_c()
    ixx, iyy, ixy = sec.get_eic()
    if warping:
        # With a unit elastic modulus the modulus-weighted "E J" and "E A_s"
        # of sectionproperties are J and A_s themselves.
        j = sec.get_ej()
        asx, asy = sec.get_eas()
        gamma = sec.get_egamma()
        sc_z = sec.get_sc()[1]
    else:
        j = asx = asy = gamma = sc_z = float("nan")
    z_min = pts[:, 1].min()
    bottom = pts[np.isclose(pts[:, 1], z_min)]
    width = bottom[:, 0].max() - bottom[:, 0].min() if len(bottom) > 1 else 0.0
    mm = 1e-3
    return SectionProperties(
        area_m2=area * mm**2,
        centroid_y_m=cy * mm,
        centroid_z_m=cz * mm,
        second_moment_y_m4=ixx * mm**4,
        second_moment_z_m4=iyy * mm**4,
        product_moment_yz_m4=ixy * mm**4,
        torsion_constant_m4=j * mm**4,
        shear_area_y_m2=asx * mm**2,
        shear_area_z_m2=asy * mm**2,
        warping_constant_m6=gamma * mm**6,
        shear_centre_z_m=sc_z * mm,
        z_min_m=z_min * mm,
        z_max_m=pts[:, 1].max() * mm,
        width_at_bottom_m=width * mm,
    )


def load_profile(name: str) -> dict:
    """The JSON profile ``railcorr/data/<name>.json`` (``points_yz_m`` and metadata)."""
    text = resources.files("railcorr.data").joinpath(f"{name}.json").read_text()
    return json.loads(text)


@lru_cache(maxsize=16)
def profile_properties(name: str, poisson_ratio: float = 0.3) -> SectionProperties:
    """Cached :func:`polygon_properties` of a packaged profile."""
    return polygon_properties(load_profile(name)["points_yz_m"], poisson_ratio)


def beam_section_from(props: SectionProperties, source: str, **override) -> BeamSection:
    """A :class:`BeamSection` (offsets from the centroid) from polygon properties."""
    values = dict(
        area_m2=props.area_m2,
        second_moment_y_m4=props.second_moment_y_m4,
        second_moment_z_m4=props.second_moment_z_m4,
        torsion_constant_m4=props.torsion_constant_m4,
        shear_area_y_m2=props.shear_area_y_m2,
        shear_area_z_m2=props.shear_area_z_m2,
        top_m=props.z_max_m - props.centroid_z_m,
        bottom_m=props.centroid_z_m - props.z_min_m,
        width_bottom_m=props.width_at_bottom_m,
        warping_constant_m6=props.warping_constant_m6,
        shear_centre_z_m=props.shear_centre_z_m - props.centroid_z_m,
        source=source,
    )
    values.update(override)
    return BeamSection(**values)


def rail_54e1_section(poisson_ratio: float = 0.3, nominal: bool = True) -> BeamSection:
    """The 54E1 beam section; ``nominal=True`` takes A, I and the centroid from EN 13674-1.

    The shear areas keep the polygon's shear coefficients ``kappa = A_s / A``
    applied to the nominal area; J is the polygon's.
    """
    props = profile_properties("54E1", poisson_ratio)
    if not nominal:
        return beam_section_from(props, "54E1 polygon (sectionproperties)")
    nom = load_profile("54E1")["nominal"]
    kappa_y = props.shear_area_y_m2 / props.area_m2
    kappa_z = props.shear_area_z_m2 / props.area_m2
    return beam_section_from(
        props,
        "EN 13674-1 nominal A, I_y, I_z, centroid; J and shear coefficients from the 54E1 polygon",
        area_m2=nom["area_m2"],
        second_moment_y_m4=nom["second_moment_y_m4"],
        second_moment_z_m4=nom["second_moment_z_m4"],
        shear_area_y_m2=kappa_y * nom["area_m2"],
        shear_area_z_m2=kappa_z * nom["area_m2"],
        top_m=nom["height_m"] - nom["centroid_height_m"],
        bottom_m=nom["centroid_height_m"],
    )


def rig_rail_section(poisson_ratio: float = 0.3) -> BeamSection:
    """The estimated 1/5-scale rig rail (``data/rig_rail.json``), polygon values throughout."""
    return beam_section_from(profile_properties("rig_rail", poisson_ratio), "rig_rail polygon (sectionproperties)")


def i_section_polygon(depth_m: float, width_m: float, web_m: float, flange_m: float) -> np.ndarray:
    """Polygon (y, z from the bottom) of a doubly symmetric I-section without root fillets, m."""
    b, h, tw, tf = width_m / 2, depth_m, web_m / 2, flange_m
    return np.array(
        [(-b, 0), (b, 0), (b, tf), (tw, tf), (tw, h - tf), (b, h - tf), (b, h), (-b, h), (-b, h - tf), (-tw, h - tf), (-tw, tf), (-b, tf)]
    )


#: IPE 200 (EN 10365): h 200 mm, b 100 mm, t_w 5.6 mm, t_f 8.5 mm (root radius
#: 12 mm neglected; the catalogue A = 28.5 cm^2, I_y = 1943 cm^4, I_z = 142 cm^4,
#: I_t = 6.98 cm^4 include it). Our estimate of the rig's "standard I-cross
#: section steel beam" (paper 2.3, size not given): docs/parameters.md.
IPE200 = dict(depth_m=0.200, width_m=0.100, web_m=0.0056, flange_m=0.0085)


@lru_cache(maxsize=4)
def i_beam_section(poisson_ratio: float = 0.3) -> BeamSection:
    """The rig's I-beam (IPE 200 estimate), properties of its polygon."""
    props = polygon_properties(i_section_polygon(**IPE200), poisson_ratio)
    return beam_section_from(props, "IPE 200 without root fillets (sectionproperties)")
