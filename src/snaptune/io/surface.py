"""Triangle-surface formats: STL, OBJ and PLY (via meshio), one file per part.

The outer surface of each component (every boundary face of its cells, quads split into
two triangles, normals pointing out of the part) is written to ``DIR/<part>.<ext>``.
Coordinates stay in world mm (LPS).
"""

from __future__ import annotations

from pathlib import Path

import meshio
import numpy as np

from ..mesh.core import Mesh
from ..mesh.topology import surface_triangles
from .atomic import atomic_paths

SURFACE_FORMATS = ("stl", "obj", "ply")


def part_surface(mesh: Mesh, component: int) -> tuple[np.ndarray, np.ndarray]:
    """(points, triangles) of one component's outer surface, compacted to its own points."""
    tris = surface_triangles(mesh, np.flatnonzero(mesh.component == component))
    used, inverse = np.unique(tris, return_inverse=True)
    return mesh.points[used], inverse.reshape(-1, 3)


def write_part_surfaces(mesh: Mesh, out_dir: str | Path, fmt: str) -> list[Path]:
    """Write every component's outer surface to ``out_dir/<name>.<fmt>``; returns the paths."""
    if fmt not in SURFACE_FORMATS:
        raise ValueError(f"surface format must be one of {SURFACE_FORMATS}, got {fmt!r}")
    out_dir = Path(out_dir)
    targets = [out_dir / f"{c.name}.{fmt}" for c in mesh.components]
    with atomic_paths(*targets) as temps:
        for ci, tmp in enumerate(temps):
            pts, tris = part_surface(mesh, ci)
            options = {"binary": True} if fmt in ("stl", "ply") else {}
            meshio.write(str(tmp), meshio.Mesh(pts, [("triangle", tris.astype(np.int32))]), file_format=fmt, **options)
    return targets
