r"""Element faces, boundary extraction and face lookup for the core mesh type.

Face tables list each face of an element with its nodes ordered so that the right-hand
normal points *out of* the element (for a positively oriented element), together with its
Abaqus face number (C3D8: S1 … S6, C3D4: S1 … S4)::

        7 ------ 6          hexahedron (VTK = Abaqus C3D8 node order)
       /|       /|          S1 bottom 0-1-2-3   S2 top 4-5-6-7
      4 ------ 5 |          S3 0-1-5-4          S4 1-2-6-5
      | 3 -----|-2          S5 2-3-7-6          S6 3-0-4-7
      |/       |/
      0 ------ 1
"""

from __future__ import annotations

import numpy as np

from .core import Mesh

#: outward-oriented local faces and their 1-based Abaqus face numbers
FACES = {
    "hexahedron": (
        np.array([[0, 3, 2, 1], [4, 5, 6, 7], [0, 1, 5, 4], [1, 2, 6, 5], [2, 3, 7, 6], [3, 0, 4, 7]]),
        np.array([1, 2, 3, 4, 5, 6]),
    ),
    "tetra": (
        np.array([[0, 2, 1], [0, 1, 3], [1, 2, 3], [0, 3, 2]]),
        np.array([1, 2, 3, 4]),
    ),
}


def _face_key(nodes: np.ndarray) -> np.ndarray:
    """Orientation-free key of each face row: its sorted node indices."""
    return np.sort(nodes, axis=1)


def all_faces(mesh: Mesh, cells: np.ndarray | None = None, width: int = 4):
    """Every face of the chosen cells with ``width`` nodes.

    Returns (cell index, Abaqus face number, (n, width) outward node array).
    """
    chosen = None if cells is None else np.zeros(mesh.n_cells, dtype=bool)
    if chosen is not None:
        chosen[cells] = True
    out_c, out_f, out_n = [], [], []
    for cell_type, (local, number) in FACES.items():
        if local.shape[1] != width:
            continue
        idx, conn = mesh.cells_of_type(cell_type)
        if chosen is not None:
            keep = chosen[idx]
            idx, conn = idx[keep], conn[keep]
        for lf, num in zip(local, number):
            out_c.append(idx)
            out_f.append(np.full(len(idx), num))
            out_n.append(conn[:, lf])
    if not out_c:
        return np.zeros(0, dtype=np.int64), np.zeros(0, dtype=np.int64), np.zeros((0, width), dtype=np.int64)
    return np.concatenate(out_c), np.concatenate(out_f), np.concatenate(out_n)


def boundary_faces(mesh: Mesh, cells: np.ndarray | None = None):
    """Faces of the chosen cells that no other chosen cell shares (the outer surface).

    Returns a dict ``width -> (cell, face number, outward nodes)`` for quads (4) and
    triangles (3).
    """
    result = {}
    for width in (4, 3):
        c, f, n = all_faces(mesh, cells, width)
        if len(c) == 0:
            continue
        _, inverse, counts = np.unique(_face_key(n), axis=0, return_inverse=True, return_counts=True)
        once = counts[inverse.reshape(-1)] == 1
        result[width] = (c[once], f[once], n[once])
    return result


def surface_triangles(mesh: Mesh, cells: np.ndarray | None = None) -> np.ndarray:
    """Outer surface of the chosen cells as outward triangles ((m, 3) point indices)."""
    tris = []
    for width, (_, _, nodes) in boundary_faces(mesh, cells).items():
        tris.append(triangulate(nodes))
    return np.concatenate(tris) if tris else np.zeros((0, 3), dtype=np.int64)


def triangulate(faces: np.ndarray) -> np.ndarray:
    """Split quads (a, b, c, d) into triangles (a, b, c), (a, c, d); triangles pass through."""
    faces = np.asarray(faces, dtype=np.int64)
    if faces.shape[1] == 3:
        return faces
    return np.concatenate([faces[:, [0, 1, 2]], faces[:, [0, 2, 3]]])


def locate_faces(mesh: Mesh, cells: np.ndarray, face_nodes: np.ndarray) -> np.ndarray:
    """Abaqus face number of the face of ``cells[i]`` whose nodes are ``face_nodes[i]``.

    ``face_nodes`` rows may be in any order; raises ValueError if a row is not a face of
    its cell.
    """
    cells = np.asarray(cells, dtype=np.int64)
    width = face_nodes.shape[1]
    c, f, n = all_faces(mesh, np.unique(cells), width)
    table = {(ci, *key): fi for ci, fi, key in zip(c.tolist(), f.tolist(), _face_key(n).tolist())}
    out = np.empty(len(cells), dtype=np.int64)
    for i, (ci, key) in enumerate(zip(cells.tolist(), _face_key(face_nodes).tolist())):
        try:
            out[i] = table[(ci, *key)]
        except KeyError:
            raise ValueError(f"nodes {face_nodes[i].tolist()} are not a face of cell {ci}") from None
    return out


def face_nodes(mesh: Mesh, pairs: np.ndarray) -> list[np.ndarray]:
    """Outward node arrays of (cell, Abaqus face number) pairs; one array per face width."""
    types = mesh.cell_types()
    offsets = mesh.block_offsets()
    out = []
    for cell, num in np.asarray(pairs).reshape(-1, 2):
        block = int(np.searchsorted(offsets, cell, side="right") - 1)
        local, numbers = FACES[types[cell]]
        out.append(mesh.blocks[block].nodes[cell - offsets[block]][local[list(numbers).index(num)]])
    return out
