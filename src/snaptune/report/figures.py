"""Pictures of a mesh for people to look at (off-screen VTK rendering via pyvista).

:func:`render_overview` writes one PNG with three views, coloured by part:

1. the whole model from the side;
2. the valve seen from the aorta (the wall cut away above the commissures);
3. a longitudinal section (plane through the aortic axis), showing wall, leaflet and LV
   thickness and the leaflet profile.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from ..io.atomic import atomic_paths
from ..mesh.core import Mesh

_VTK_TYPE = {"hexahedron": 12, "tetra": 10, "wedge": 13}
_PALETTE = ["#c8b4a0", "#2ca02c", "#ff7f0e", "#d62728", "#9467bd", "#8c564b", "#1f77b4", "#e6c300"]


def to_pyvista(mesh: Mesh):
    """The mesh as a ``pyvista.UnstructuredGrid`` with cell data ``component``."""
    import pyvista as pv

    cells = np.concatenate(
        [np.hstack([np.full((len(b.nodes), 1), b.nodes.shape[1]), b.nodes]).ravel() for b in mesh.blocks]
    )
    types = np.concatenate([np.full(len(b.nodes), _VTK_TYPE[b.type], dtype=np.uint8) for b in mesh.blocks])
    grid = pv.UnstructuredGrid(cells, types, mesh.points)
    grid.cell_data["component"] = mesh.component
    return grid


def render_overview(mesh: Mesh, path: str | Path, title: str = "", axis: np.ndarray | None = None) -> Path:
    """Render the three-view overview PNG to ``path`` atomically.

    ``axis`` is the aortic axis direction (default +z, the template frame); views are set
    up around it and the mesh centroid.
    """
    import pyvista as pv

    axis = np.asarray([0.0, 0.0, 1.0] if axis is None else axis, dtype=np.float64)
    axis /= np.linalg.norm(axis)
    grid = to_pyvista(mesh)
    colours = [_PALETTE[i % len(_PALETTE)] for i in range(len(mesh.components))]
    centre = mesh.points.mean(axis=0)
    side = np.cross(axis, [1.0, 0.0, 0.0] if abs(axis[0]) < 0.9 else [0.0, 1.0, 0.0])
    side /= np.linalg.norm(side)
    extent = float(np.ptp(mesh.points, axis=0).max())

    plotter = pv.Plotter(off_screen=True, window_size=(1800, 640), shape=(1, 3), border=False)

    def add_parts(data, opacity=1.0, edges=True):
        for ci, comp in enumerate(mesh.components):
            part = data.extract_cells(np.flatnonzero(np.asarray(data.cell_data["component"]) == ci))
            if part.n_cells:
                plotter.add_mesh(part, color=colours[ci], show_edges=edges, opacity=opacity, label=comp.name)

    def camera(direction, up):
        plotter.camera.focal_point = centre
        plotter.camera.position = centre + direction * 2.6 * extent
        plotter.camera.up = up
        plotter.reset_camera()

    plotter.subplot(0, 0)
    add_parts(grid)
    plotter.add_legend(bcolor="white", size=(0.28, 0.28))
    plotter.add_text(title or "model", font_size=10)
    camera(side + 0.3 * axis, axis)

    plotter.subplot(0, 1)
    leaflets = [i for i, c in enumerate(mesh.components) if c.name.startswith("leaflet")]
    tops = [mesh.points[np.unique(mesh.blocks[0].nodes[mesh.component == i]) if mesh.blocks else []] for i in leaflets]
    cut_height = max(float((t @ axis).max()) for t in tops) + 1.0 if tops else float(centre @ axis)
    below = grid.clip(normal=axis, origin=axis * cut_height, invert=True)
    add_parts(below)
    plotter.add_text("valve seen from the aorta", font_size=10)
    camera(axis + 0.25 * side, np.cross(side, axis))

    plotter.subplot(0, 2)
    section = grid.slice(normal=np.cross(axis, side), origin=centre)
    add_parts(section, edges=True)
    plotter.add_text("section through the axis", font_size=10)
    camera(np.cross(axis, side), axis)

    path = Path(path)
    with atomic_paths(path) as (tmp,):
        plotter.screenshot(str(tmp))
    plotter.close()
    return path
