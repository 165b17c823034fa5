"""Silo geometry for LIGGGHTS: STL meshes grainflow writes itself, levels and processor grids.

LIGGGHTS primitive walls are infinite planes, so a floor with a hole has to be a mesh. The floor
is triangulated on the 4 × 4 grid of x and y break points (walls and orifice edges): 8 rectangles,
16 triangles, every edge shared by exactly two triangles or on the border (no T-junctions, which
LIGGGHTS's edge/corner contact detection would treat as free edges).
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
from numpy.typing import NDArray

from orchestrator.analysis.silo import orifice_bounds
from orchestrator.analysis.silo_levels import (  # noqa: F401  (the deck's names for the shared levels)
    CATCH_DEPTH, COUNT_DEPTH, DELETE_DEPTH, DOMAIN_DEPTH, RECYCLE_GAP, RECYCLE_THICKNESS, SiloLevels,
    expected_grain_count, silo_levels)
from orchestrator.io.atomic import atomic_write_text
from orchestrator.scene import SiloGeometry


#: Circles are polygons of sides about a grain long, at least MIN_CIRCLE_SEGMENTS of them.
MIN_CIRCLE_SEGMENTS = 48


def circle_segments(diameter: float, d: float) -> int:
    """Sides of the polygon standing for a circle of ``diameter`` [m] (grains of diameter d [m])."""
    return max(MIN_CIRCLE_SEGMENTS, math.ceil(math.pi * diameter / d))


def inscribed_radius(radius: float, segments: int) -> float:
    """Radius of the circle inscribed in the regular polygon of ``segments`` sides around ``radius`` [m]:
    a grain inside it never crosses the polygonal wall."""
    return radius * math.cos(math.pi / segments)


def rectangle_grid_triangles(xs: NDArray[np.float64], ys: NDArray[np.float64], z: float,
                             holes: frozenset[tuple[int, int]] = frozenset()) -> NDArray[np.float64]:
    """Triangles (n, 3, 3) tiling the grid cells of break points ``xs`` × ``ys`` at height z [m],
    skipping cells (i, j) in ``holes``; counter-clockwise seen from +z (normal +z)."""
    triangles = []
    for i in range(len(xs) - 1):
        for j in range(len(ys) - 1):
            if (i, j) in holes:
                continue
            a = (xs[i], ys[j], z)
            b = (xs[i + 1], ys[j], z)
            c = (xs[i + 1], ys[j + 1], z)
            d = (xs[i], ys[j + 1], z)
            triangles += [(a, b, c), (a, c, d)]
    return np.asarray(triangles, dtype=float).reshape(-1, 3, 3)


def _break_points(lo: float, hi: float, width: float) -> NDArray[np.float64]:
    # An orifice touching a wall (or spanning the width) has coincident points: drop them, so
    # no zero-area triangle is written.
    return np.unique(np.array([0.0, lo, hi, width]))


def floor_triangles(geo: SiloGeometry) -> NDArray[np.float64]:
    """The floor z = 0 with the rectangular orifice cut out."""
    x0, x1, y0, y1 = orifice_bounds(geo)
    xs = _break_points(x0, x1, geo.width_x)
    ys = _break_points(y0, y1, geo.width_y)
    hole = (int(np.searchsorted(xs, x0)), int(np.searchsorted(ys, y0)))
    return rectangle_grid_triangles(xs, ys, 0.0, frozenset({hole}))


def lid_triangles(geo: SiloGeometry) -> NDArray[np.float64]:
    """The plate closing the orifice while the silo fills."""
    x0, x1, y0, y1 = orifice_bounds(geo)
    return rectangle_grid_triangles(np.array([x0, x1]), np.array([y0, y1]), 0.0)


def counting_triangles(geo: SiloGeometry, d: float) -> NDArray[np.float64]:
    """Counting plane COUNT_DEPTH·d below the floor, one diameter wider than the orifice each side
    (clipped to the box), so every grain falling out crosses it."""
    x0, x1, y0, y1 = orifice_bounds(geo)
    xs = np.array([max(x0 - d, 0.0), min(x1 + d, geo.width_x)])
    ys = np.array([max(y0 - d, 0.0), min(y1 + d, geo.width_y)])
    return rectangle_grid_triangles(xs, ys, -COUNT_DEPTH * d)


def stl_text(triangles: NDArray[np.float64], name: str) -> str:
    """ASCII STL of ``triangles`` (n, 3, 3) [m], coordinates to 12 significant digits."""
    lines = [f"solid {name}"]
    for tri in triangles:
        normal = np.cross(tri[1] - tri[0], tri[2] - tri[0])
        normal = normal / np.linalg.norm(normal)
        lines.append(f"  facet normal {normal[0]:.6g} {normal[1]:.6g} {normal[2]:.6g}")
        lines.append("    outer loop")
        lines += [f"      vertex {v[0]:.12e} {v[1]:.12e} {v[2]:.12e}" for v in tri]
        lines.append("    endloop")
        lines.append("  endfacet")
    lines.append(f"endsolid {name}")
    return "\n".join(lines) + "\n"


def write_silo_meshes(geo: SiloGeometry, d: float, folder: Path) -> dict[str, Path]:
    """Write floor.stl, lid.stl and count.stl into ``folder``; returns name → path."""
    meshes = {
        "floor": floor_triangles(geo),
        "lid": lid_triangles(geo),
        "count": counting_triangles(geo, d),
    }
    return {name: atomic_write_text(folder / f"{name}.stl", stl_text(tri, name)) for name, tri in meshes.items()}


def processor_grid(np_: int, width_x: float, width_y: float) -> tuple[int, int, int]:
    """(Px, Py, 1): split the floor plan, never z.

    Grains fill the bottom of the box, so a z split leaves ranks idle (measured on a settled
    15 500-grain silo: a z split on 2 ranks ran 0.94× as fast as 1 rank, an x split 1.53×). Among
    factorisations Px·Py = np the one whose sub-domains are closest to square is chosen
    (ties go to the x split).
    """
    best = (np_, 1, 1)
    best_score = math.inf
    for px in range(np_, 0, -1):
        if np_ % px:
            continue
        py = np_ // px
        score = abs(math.log((width_x / px) / (width_y / py)))
        if score < best_score - 1e-12:
            best, best_score = (px, py, 1), score
    return best
