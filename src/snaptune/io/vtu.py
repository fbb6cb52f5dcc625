"""Lossless VTU storage of the core mesh type.

``mesh.vtu`` (VTK XML unstructured grid, binary, float64 points) holds what ParaView and
3D Slicer show: points, cells, cell data ``component`` (int32, colour by part) and
``thickness_direction``, and one point-data mask ``nset:<name>`` per node set.
``mesh.vtu.json`` beside it holds what VTU cannot express: component names and kinds,
base-surface faces, node sets, element-face surfaces and the provenance of the file.
Reading a VTU without its sidecar still works (components are then numbered).
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import meshio
import numpy as np

from ..mesh.core import CellBlock, Component, Mesh
from .atomic import atomic_paths

FORMAT = "snaptune-mesh"
FORMAT_VERSION = 1


class MeshReadError(ValueError):
    """A file is missing, is not a mesh, or its contents are inconsistent."""


def sidecar_path(path: str | Path) -> Path:
    path = Path(path)
    return path.with_name(path.name + ".json")


def write_vtu(mesh: Mesh, path: str | Path, provenance: dict[str, Any] | None = None) -> Path:
    """Write ``mesh`` to ``path`` (.vtu) and its sidecar, atomically; returns ``path``."""
    path = Path(path)
    offsets = mesh.block_offsets()
    per_block = lambda arr: [arr[a:b] for a, b in zip(offsets[:-1], offsets[1:])]  # noqa: E731
    point_data = {}
    for name, ids in mesh.node_sets.items():
        mask = np.zeros(mesh.n_points, dtype=np.uint8)
        mask[ids] = 1
        point_data[f"nset:{name}"] = mask
    out = meshio.Mesh(
        mesh.points,
        [(b.type, b.nodes) for b in mesh.blocks],
        point_data=point_data,
        cell_data={
            "component": per_block(mesh.component.astype(np.int32)),
            "thickness_direction": per_block(mesh.thickness_dir),
        },
    )
    meta = {
        "format": FORMAT,
        "version": FORMAT_VERSION,
        "units": "mm",
        "frame": "LPS",
        "components": [
            {"name": c.name, "kind": c.kind, "base_faces": c.base_faces.tolist()} for c in mesh.components
        ],
        "node_sets": {k: v.tolist() for k, v in mesh.node_sets.items()},
        "surfaces": {k: v.tolist() for k, v in mesh.surfaces.items()},
        "provenance": provenance or {},
    }
    with atomic_paths(path, sidecar_path(path)) as (tmp_vtu, tmp_json):
        meshio.vtu.write(str(tmp_vtu), out, binary=True, compression="zlib")
        tmp_json.write_text(json.dumps(meta))
    return path


def read_vtu(path: str | Path) -> Mesh:
    """Read a mesh written by :func:`write_vtu` (or any VTU with hex/tet/wedge cells)."""
    path = Path(path)
    if not path.is_file():
        raise MeshReadError(f"mesh file {path} does not exist")
    try:
        raw = meshio.vtu.read(str(path))
    except Exception as err:  # meshio raises many types for corrupt input
        raise MeshReadError(f"{path} is not a readable VTU mesh ({type(err).__name__}: {str(err).splitlines()[0] if str(err) else 'corrupt file'})") from None
    blocks = [CellBlock(c.type, c.data) for c in raw.cells if c.type in ("hexahedron", "tetra", "wedge")]
    if not blocks or len(raw.points) == 0:
        raise MeshReadError(f"{path} holds no volumetric cells (hexahedra, tetrahedra or wedges)")
    keep = [i for i, c in enumerate(raw.cells) if c.type in ("hexahedron", "tetra", "wedge")]

    def cell_array(name: str, default) -> np.ndarray:
        if name in raw.cell_data:
            return np.concatenate([np.asarray(raw.cell_data[name][i]) for i in keep])
        return default

    n_cells = sum(len(b.nodes) for b in blocks)
    component = cell_array("component", np.zeros(n_cells, dtype=np.int32)).reshape(-1)
    thickness = cell_array("thickness_direction", np.zeros((n_cells, 3)))
    meta_path = sidecar_path(path)
    if meta_path.is_file():
        try:
            meta = json.loads(meta_path.read_text())
        except json.JSONDecodeError as err:
            raise MeshReadError(f"sidecar {meta_path} is not valid JSON ({err.msg}); delete it or rewrite the mesh") from None
        if meta.get("format") != FORMAT:
            raise MeshReadError(f"sidecar {meta_path} is not a snaptune mesh description")
        components = [
            Component(c["name"], c["kind"], np.asarray(c["base_faces"], dtype=np.int64).reshape(-1, len(c["base_faces"][0]) if c["base_faces"] else 4))
            for c in meta["components"]
        ]
        node_sets = meta["node_sets"]
        surfaces = meta["surfaces"]
    else:
        components = [Component(f"component_{i}") for i in range(int(component.max()) + 1 if component.size else 1)]
        node_sets = {k[5:]: np.flatnonzero(v) for k, v in raw.point_data.items() if k.startswith("nset:")}
        surfaces = {}
    try:
        return Mesh(
            points=raw.points,
            blocks=blocks,
            component=component,
            components=components,
            thickness_dir=thickness,
            node_sets=node_sets,
            surfaces=surfaces,
        )
    except ValueError as err:
        raise MeshReadError(f"{path}: inconsistent mesh ({err})") from None


def read_provenance(path: str | Path) -> dict[str, Any]:
    """The provenance record stored in a mesh's sidecar ({} if there is none)."""
    meta_path = sidecar_path(path)
    return json.loads(meta_path.read_text()).get("provenance", {}) if meta_path.is_file() else {}
