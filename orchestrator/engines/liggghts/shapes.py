"""Wall meshes of the cylindrical silo and the wedge hopper, built with pyvista and checked.

The box silo's floor is a 16-triangle grid (:mod:`.geometry`); the other shapes have curved or
inclined walls, meshed here from a profile in the x–z plane:

* ``silo_cylinder``: the profile orifice edge → (cone) → cylinder wall → top is revolved about the
  vertical axis (``extrude_rotate``), so cone and cylinder share their ring of vertices (no
  T-junction, which LIGGGHTS's edge contact would treat as a free edge). The lid and the top cap
  are triangulated from the container's own rim points, and container + lid + cap must be a closed
  manifold surface (no open edge): the container is watertight but for its top.
* ``hopper_wedge``: each side's profile (orifice edge → inclined wall → vertical wall → top) is
  extruded across the depth; the mesh must be manifold with its free edges only on the front and
  back planes, the slot's edges and the top.

The container is written as ``floor.stl`` (the wall that holds the grains and has the orifice in it,
whatever its shape), the plate closing the orifice as ``lid.stl`` and the counting surface one
diameter below the orifice as ``count.stl``, so the deck is the same for every shape.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Union

import numpy as np
import pyvista as pv
from numpy.typing import NDArray

from orchestrator.engines.liggghts.geometry import COUNT_DEPTH, circle_segments, stl_text
from orchestrator.errors import SolverError
from orchestrator.io.atomic import atomic_write_text
from orchestrator.scene import CylinderSiloGeometry, WedgeHopperGeometry

Shape = Union[CylinderSiloGeometry, WedgeHopperGeometry]
#: Profile segments are cut to at most this many grain diameters (long sliver triangles make
#: LIGGGHTS's neighbour search of mesh elements costly).
SEGMENT_LENGTH = 2.0


def _profile(points: list[tuple[float, float, float]], d: float) -> pv.PolyData:
    """A polyline through ``points`` [m], each segment cut into pieces of at most SEGMENT_LENGTH d."""
    dense = [np.asarray(points[0], dtype=float)]
    for a, b in zip(points[:-1], points[1:]):
        a, b = np.asarray(a, dtype=float), np.asarray(b, dtype=float)
        pieces = max(1, math.ceil(np.linalg.norm(b - a) / (SEGMENT_LENGTH * d)))
        dense += [a + (b - a) * k / pieces for k in range(1, pieces + 1)]
    return pv.lines_from_points(np.array(dense))


def _triangles(mesh: pv.PolyData) -> NDArray[np.float64]:
    """(n, 3, 3) triangle corners [m] of a mesh, zero-area triangles dropped."""
    mesh = mesh.triangulate().clean()
    faces = mesh.faces.reshape(-1, 4)[:, 1:]
    corners = mesh.points[faces]
    area = 0.5 * np.linalg.norm(np.cross(corners[:, 1] - corners[:, 0], corners[:, 2] - corners[:, 0]), axis=1)
    return corners[area > 1e-12 * float(np.max(area))]


def _polygon(rim: NDArray[np.float64]) -> pv.PolyData:
    """The planar polygon through ``rim``'s points (in order), triangulated."""
    return pv.PolyData(rim, faces=np.concatenate(([len(rim)], np.arange(len(rim))))).triangulate()


def _ring(mesh: pv.PolyData, centre: tuple[float, float], radius: float, z: float, tol: float) -> NDArray[np.float64]:
    """The mesh's points on the circle of ``radius`` about the vertical axis through ``centre`` at
    height z [m] (within ``tol``), exactly as they are, ordered by angle."""
    dx, dy = mesh.points[:, 0] - centre[0], mesh.points[:, 1] - centre[1]
    on = (np.abs(mesh.points[:, 2] - z) < tol) & (np.abs(np.hypot(dx, dy) - radius) < tol)
    return mesh.points[on][np.argsort(np.arctan2(dy[on], dx[on]))]


def cylinder_meshes(geo: CylinderSiloGeometry, d: float) -> dict[str, pv.PolyData]:
    """Container (cone or flat floor + cylinder), lid and counting disc of a cylindrical silo."""
    r_o, r_s, top = geo.orifice_diameter / 2.0, geo.diameter / 2.0, geo.hopper_top
    cx, cy = geo.center
    n = circle_segments(geo.diameter, d)
    profile = _profile([(r_o, 0.0, 0.0), (r_s, 0.0, top), (r_s, 0.0, geo.height)], d)
    tol = 1e-6 * geo.diameter  # VTK's revolution writes single-precision points (7 digits)
    # the revolution's last ring repeats the first to rounding: merged, so the seam is no free edge
    container = profile.extrude_rotate(resolution=n, capping=False).triangulate().clean(tolerance=tol, absolute=True)
    container.translate((cx, cy, 0.0), inplace=True)
    lid = _polygon(_ring(container, (cx, cy), r_o, 0.0, tol))
    count_n = circle_segments(geo.orifice_diameter + 2 * d, d)
    angles = 2.0 * math.pi * np.arange(count_n) / count_n
    reach = (r_o + d) / math.cos(math.pi / count_n)  # the polygon contains the circle r_o + d
    count = _polygon(np.column_stack((cx + reach * np.cos(angles), cy + reach * np.sin(angles),
                                      np.full(count_n, -COUNT_DEPTH * d))))
    cap = _polygon(_ring(container, (cx, cy), r_s, geo.height, tol))
    closed = pv.merge([container, lid, cap]).clean()
    if closed.n_open_edges or not closed.is_manifold:
        raise SolverError(f"the cylinder's wall mesh is not watertight: {closed.n_open_edges} open edges once "
                          "closed by its lid and top")
    return {"floor": container, "lid": lid, "count": count}


def wedge_meshes(geo: WedgeHopperGeometry, d: float) -> dict[str, pv.PolyData]:
    """Inclined and vertical side walls, lid and counting plate of a wedge hopper."""
    x0, x1 = geo.center[0] - geo.orifice_x / 2.0, geo.center[0] + geo.orifice_x / 2.0
    top, height, depth = geo.hopper_top, geo.height, geo.width_y
    sides = [_profile([(x, 0.0, 0.0), (wall, 0.0, top), (wall, 0.0, height)], d)
             for x, wall in ((x0, 0.0), (x1, geo.width_x))]
    stations = np.linspace(0.0, depth, max(1, math.ceil(depth / (SEGMENT_LENGTH * d))) + 1)

    def sheet(side: pv.PolyData) -> pv.PolyData:
        # the profile swept across the depth: a structured grid of profile points × depth stations
        px, py = np.meshgrid(side.points[:, 0], stations, indexing="ij")
        pz, _ = np.meshgrid(side.points[:, 2], stations, indexing="ij")
        return pv.StructuredGrid(px[..., None], py[..., None], pz[..., None]).extract_surface(algorithm="dataset_surface")

    container = pv.merge([sheet(side) for side in sides]).triangulate().clean()

    def plate(xa: float, xb: float, z: float) -> pv.PolyData:
        return _polygon(np.array([(xa, 0.0, z), (xb, 0.0, z), (xb, depth, z), (xa, depth, z)]))

    edges = container.extract_feature_edges(boundary_edges=True, non_manifold_edges=False, feature_edges=False,
                                            manifold_edges=False)
    non_manifold = container.extract_feature_edges(boundary_edges=False, non_manifold_edges=True,
                                                   feature_edges=False, manifold_edges=False)
    tol = 1e-6 * max(geo.width_x, height)
    p = edges.points
    on_border = ((np.abs(p[:, 1]) < tol) | (np.abs(p[:, 1] - depth) < tol) | (np.abs(p[:, 2]) < tol)
                 | (np.abs(p[:, 2] - height) < tol))
    if non_manifold.n_cells or not on_border.all():
        raise SolverError("the wedge hopper's wall mesh has free or non-manifold edges inside its walls")
    return {"floor": container, "lid": plate(x0, x1, 0.0),
            "count": plate(max(x0 - d, 0.0), min(x1 + d, geo.width_x), -COUNT_DEPTH * d)}


def shape_meshes(geo: Shape, d: float) -> dict[str, pv.PolyData]:
    """The floor (container), lid and count meshes of ``geo`` (checked, see the module docstring)."""
    return cylinder_meshes(geo, d) if isinstance(geo, CylinderSiloGeometry) else wedge_meshes(geo, d)


def write_shape_meshes(geo: Shape, d: float, folder: Path) -> dict[str, Path]:
    """Write floor.stl, lid.stl and count.stl of ``geo`` into ``folder``; returns name → path."""
    return {name: atomic_write_text(folder / f"{name}.stl", stl_text(_triangles(mesh), name))
            for name, mesh in shape_meshes(geo, d).items()}
