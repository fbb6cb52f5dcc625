"""Abaqus / CalculiX input (.inp) writer for the core mesh type.

Layout of the written model (all names upper case, 1-based ids):

* ``*NODE, NSET=NALL`` — every point, ``id, x, y, z`` in mm (``%.10g``: at most 17 characters a field);
* ``*ELEMENT, TYPE=<type>, ELSET=<PART>`` — one block per part and element type; hexes as
  C3D8 (or C3D8I / C3D8R), tetrahedra C3D4, wedges C3D6; node order as VTK;
* ``*NSET`` per node set, at most 16 ids a line;
* ``*SURFACE, TYPE=ELEMENT`` per element-face surface (``id, S<k>``);
* ``*MATERIAL`` / ``*ELASTIC`` / ``*DENSITY`` and ``*SOLID SECTION`` per part.

No step is written; :mod:`snaptune.simulate` appends one. meshio's Abaqus writer is not
used: CalculiX rejects its element names and over-long number fields.
"""

from __future__ import annotations

from collections.abc import Iterable, Mapping
from pathlib import Path

import numpy as np

from ..materials import Material, default_material
from ..mesh.core import Mesh
from .atomic import atomic_paths

HEX_TYPES = ("C3D8", "C3D8I", "C3D8R")
_OTHER_TYPES = {"tetra": "C3D4", "wedge": "C3D6"}


def set_name(name: str) -> str:
    """Abaqus-safe upper-case name: letters, digits and underscores, starting with a letter."""
    clean = "".join(ch if ch.isalnum() else "_" for ch in name).upper()
    return clean if clean[:1].isalpha() else f"S_{clean}"


def _id_lines(ids: Iterable[int], per_line: int = 16) -> list[str]:
    ids = list(ids)
    return [", ".join(str(i) for i in ids[k : k + per_line]) for k in range(0, len(ids), per_line)]


def inp_text(mesh: Mesh, materials: Mapping[str, Material] | None = None, hex_type: str = "C3D8") -> str:
    """The model as Abaqus input text (no step)."""
    if hex_type not in HEX_TYPES:
        raise ValueError(f"hex element type must be one of {HEX_TYPES}, got {hex_type!r}")
    materials = dict(materials or {})
    lines = ["*HEADING", "snaptune aortic-root model; units mm, N, MPa, tonne; frame LPS", "*NODE, NSET=NALL"]
    lines += [f"{i + 1}, {x:.10g}, {y:.10g}, {z:.10g}" for i, (x, y, z) in enumerate(mesh.points)]
    offsets = mesh.block_offsets()
    for ci, comp in enumerate(mesh.components):
        for block, start in zip(mesh.blocks, offsets[:-1]):
            sel = np.flatnonzero(mesh.component[start : start + len(block.nodes)] == ci)
            if not sel.size:
                continue
            etype = hex_type if block.type == "hexahedron" else _OTHER_TYPES[block.type]
            lines.append(f"*ELEMENT, TYPE={etype}, ELSET={set_name(comp.name)}")
            conn = block.nodes[sel] + 1
            lines += [f"{start + s + 1}, " + ", ".join(map(str, row)) for s, row in zip(sel, conn.tolist())]
    for name, ids in mesh.node_sets.items():
        lines.append(f"*NSET, NSET={set_name(name)}")
        lines += _id_lines(np.unique(ids) + 1)
    for name, pairs in mesh.surfaces.items():
        lines.append(f"*SURFACE, NAME={set_name(name)}, TYPE=ELEMENT")
        lines += [f"{c + 1}, S{f}" for c, f in pairs.tolist()]
    for comp in mesh.components:
        if not np.any(mesh.component == mesh.component_index(comp.name)):
            continue
        mat = materials.get(comp.name) or default_material(comp.name, comp.kind)
        part = set_name(comp.name)
        lines += [
            f"*MATERIAL, NAME=M_{part}",
            "*ELASTIC",
            f"{mat.youngs_modulus:.6g}, {mat.poissons_ratio:.6g}",
            "*DENSITY",
            f"{mat.density:.6g}",
            f"*SOLID SECTION, ELSET={part}, MATERIAL=M_{part}",
        ]
    return "\n".join(lines) + "\n"


def write_inp(
    mesh: Mesh,
    path: str | Path,
    materials: Mapping[str, Material] | None = None,
    hex_type: str = "C3D8",
    step: str = "",
) -> Path:
    """Write the model (plus an optional step text) to ``path`` atomically."""
    text = inp_text(mesh, materials, hex_type) + step
    with atomic_paths(path) as (tmp,):
        tmp.write_text(text)
    return Path(path)
