r"""Through-thickness hex columns: the stack of cells under each base-surface face.

Starting at a base face, a column enters its hex through that face, leaves through the
opposite face, and continues into the next hex of the same component that shares the exit
face, until the component's other surface is reached::

      exit face of cell 2   +-----+        thickness of the column =
                            |  2  |          sum over its cells of
                            +-----+          |centroid(exit face) - centroid(entry face)|
                            |  1  |
      base face (entry)     +=====+

Topology is computed once (:func:`hex_columns`); the length is then a cheap gather on any
point set with the same topology (:func:`column_thickness`), e.g. a deformed mesh.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .core import Mesh
from .topology import FACES, _face_key

#: opposite local faces of a hexahedron (indices into FACES["hexahedron"])
_OPPOSITE = np.array([1, 0, 4, 5, 2, 3])


@dataclass
class Columns:
    """``entry`` and ``exit`` are (n_steps, 4) node ids; ``column`` maps each step to its base face."""

    entry: np.ndarray
    exit: np.ndarray
    column: np.ndarray
    n_columns: int


def hex_columns(mesh: Mesh, component: int) -> Columns:
    """Columns under every base face of one hexahedral component."""
    local = FACES["hexahedron"][0]
    cells, conn = mesh.cells_of_type("hexahedron")
    mine = mesh.component[cells] == component
    cells, conn = cells[mine], conn[mine]
    faces = conn[:, local]  # (n, 6, 4)
    keys = _face_key(faces.reshape(-1, 4))
    owners: dict[tuple, list[int]] = {}
    for flat, key in enumerate(map(tuple, keys.tolist())):
        owners.setdefault(key, []).append(flat)
    base = mesh.components[component].base_faces
    entry, exit_, column = [], [], []
    for col, face in enumerate(_face_key(base).tolist()):
        flats = owners.get(tuple(face), [])
        visited = set()
        while flats:
            flat = next((f for f in flats if f // 6 not in visited), None)
            if flat is None:
                break
            cell, lf = divmod(flat, 6)
            visited.add(cell)
            out = faces[cell, _OPPOSITE[lf]]
            entry.append(faces[cell, lf])
            exit_.append(out)
            column.append(col)
            flats = owners[tuple(sorted(out.tolist()))]
    as_array = lambda v: np.asarray(v, dtype=np.int64).reshape(-1, 4)  # noqa: E731
    return Columns(as_array(entry), as_array(exit_), np.asarray(column, dtype=np.int64), len(base))


def column_thickness(points: np.ndarray, columns: Columns) -> np.ndarray:
    """Through-thickness length (mm) of every column, in base-face order."""
    step = np.linalg.norm(points[columns.exit].mean(axis=1) - points[columns.entry].mean(axis=1), axis=1)
    return np.bincount(columns.column, weights=step, minlength=columns.n_columns)
