"""The one mesh type every stage of snaptune reads and writes.

A :class:`Mesh` is a volumetric finite-element mesh in world millimetres (LPS, as
DICOM/ITK): points, cell blocks of one element type each, and the anatomical meta-data the
pipeline needs:

* ``component[c]`` — the part (aortic wall, leaflet, LV myocardium, calcium …) of cell ``c``,
  an index into ``components``; cells are numbered block after block;
* ``thickness_dir[c]`` — unit through-thickness direction of cell ``c`` in the template
  (zero where a part has no thickness direction, e.g. calcium);
* per component its *base surface* (``Component.base_faces``): the faces that image labels
  describe, as node-index tuples oriented with the normal pointing out of the tissue;
* ``node_sets`` — named node-index arrays (boundary conditions);
* ``surfaces`` — named element-face surfaces as ``(cell, face)`` pairs, ``face`` the
  1-based Abaqus face number (S1 … S6 for C3D8, S1 … S4 for C3D4).

All indices are 0-based in memory; writers for 1-based formats convert.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

#: Nodes per cell for the element types we support (VTK / Abaqus node order).
NODES_PER_CELL = {"hexahedron": 8, "tetra": 4, "wedge": 6}
COMPONENT_KINDS = ("tissue", "calcium")


@dataclass
class CellBlock:
    """Cells of one element type: ``nodes`` is an (n, k) int64 array of point indices."""

    type: str
    nodes: np.ndarray

    def __post_init__(self) -> None:
        if self.type not in NODES_PER_CELL:
            raise ValueError(f"unsupported cell type {self.type!r}; use one of {sorted(NODES_PER_CELL)}")
        self.nodes = np.asarray(self.nodes, dtype=np.int64).reshape(-1, NODES_PER_CELL[self.type])


@dataclass
class Component:
    """One anatomical part.

    ``base_faces`` is an (m, 3) or (m, 4) int64 array of point indices of the part's base
    surface (triangles or quads), normals pointing out of the tissue.
    """

    name: str
    kind: str = "tissue"
    base_faces: np.ndarray = field(default_factory=lambda: np.zeros((0, 4), dtype=np.int64))

    def __post_init__(self) -> None:
        if self.kind not in COMPONENT_KINDS:
            raise ValueError(f"component {self.name!r}: kind must be one of {COMPONENT_KINDS}, got {self.kind!r}")
        faces = np.asarray(self.base_faces, dtype=np.int64)
        self.base_faces = faces.reshape(-1, faces.shape[-1] if faces.ndim == 2 and faces.size else 4)


@dataclass
class Mesh:
    """Volumetric mesh in world mm with components, base surfaces, sets and surfaces."""

    points: np.ndarray
    blocks: list[CellBlock]
    component: np.ndarray
    components: list[Component]
    thickness_dir: np.ndarray | None = None
    node_sets: dict[str, np.ndarray] = field(default_factory=dict)
    surfaces: dict[str, np.ndarray] = field(default_factory=dict)

    def __post_init__(self) -> None:
        self.points = np.ascontiguousarray(self.points, dtype=np.float64).reshape(-1, 3)
        self.component = np.asarray(self.component, dtype=np.int32).reshape(-1)
        n = self.n_cells
        if self.thickness_dir is None:
            self.thickness_dir = np.zeros((n, 3))
        self.thickness_dir = np.asarray(self.thickness_dir, dtype=np.float64).reshape(-1, 3)
        self.node_sets = {k: np.asarray(v, dtype=np.int64).reshape(-1) for k, v in self.node_sets.items()}
        self.surfaces = {k: np.asarray(v, dtype=np.int64).reshape(-1, 2) for k, v in self.surfaces.items()}
        self.validate()

    # ------------------------------------------------------------------ structure
    @property
    def n_points(self) -> int:
        return len(self.points)

    @property
    def n_cells(self) -> int:
        return sum(len(b.nodes) for b in self.blocks)

    @property
    def component_names(self) -> list[str]:
        return [c.name for c in self.components]

    def component_index(self, name: str) -> int:
        """Index of the component called ``name`` (KeyError listing the names otherwise)."""
        for i, c in enumerate(self.components):
            if c.name == name:
                return i
        raise KeyError(f"no component {name!r}; the mesh has {self.component_names}")

    def block_offsets(self) -> np.ndarray:
        """Global index of the first cell of each block, plus the total (len = blocks + 1)."""
        return np.concatenate([[0], np.cumsum([len(b.nodes) for b in self.blocks])]).astype(np.int64)

    def cells_of_type(self, cell_type: str) -> tuple[np.ndarray, np.ndarray]:
        """All cells of one type: (global cell indices, (n, k) node array)."""
        offsets = self.block_offsets()
        idx, nodes = [], []
        for b, start in zip(self.blocks, offsets[:-1]):
            if b.type == cell_type:
                idx.append(np.arange(start, start + len(b.nodes)))
                nodes.append(b.nodes)
        k = NODES_PER_CELL[cell_type]
        if not idx:
            return np.zeros(0, dtype=np.int64), np.zeros((0, k), dtype=np.int64)
        return np.concatenate(idx), np.concatenate(nodes)

    def cell_types(self) -> np.ndarray:
        """Element type name of every cell (global cell order)."""
        return np.concatenate([np.full(len(b.nodes), b.type, dtype=object) for b in self.blocks]) if self.blocks else np.zeros(0, dtype=object)

    # ------------------------------------------------------------------ checks
    def validate(self) -> None:
        """Raise ValueError naming the first inconsistency found."""
        n, p = self.n_cells, self.n_points
        if len(self.component) != n:
            raise ValueError(f"component has {len(self.component)} entries for {n} cells")
        if len(self.thickness_dir) != n:
            raise ValueError(f"thickness_dir has {len(self.thickness_dir)} rows for {n} cells")
        if n and (self.component.min() < 0 or self.component.max() >= len(self.components)):
            raise ValueError("component ids must index the component list")
        for b in self.blocks:
            if b.nodes.size and (b.nodes.min() < 0 or b.nodes.max() >= p):
                raise ValueError(f"{b.type} block refers to points outside 0..{p - 1}")
        for c in self.components:
            if c.base_faces.size and (c.base_faces.min() < 0 or c.base_faces.max() >= p):
                raise ValueError(f"base surface of {c.name!r} refers to missing points")
        for name, ids in self.node_sets.items():
            if ids.size and (ids.min() < 0 or ids.max() >= p):
                raise ValueError(f"node set {name!r} refers to missing points")
        for name, pairs in self.surfaces.items():
            if pairs.size and (pairs[:, 0].min() < 0 or pairs[:, 0].max() >= n or pairs[:, 1].min() < 1):
                raise ValueError(f"surface {name!r} refers to missing cells or faces")
        if not np.all(np.isfinite(self.points)):
            raise ValueError("mesh points contain NaN or infinite coordinates")

    def copy(self, points: np.ndarray | None = None) -> "Mesh":
        """Deep copy, optionally with new point coordinates (same topology)."""
        return Mesh(
            points=(self.points if points is None else points).copy(),
            blocks=[CellBlock(b.type, b.nodes.copy()) for b in self.blocks],
            component=self.component.copy(),
            components=[Component(c.name, c.kind, c.base_faces.copy()) for c in self.components],
            thickness_dir=self.thickness_dir.copy(),
            node_sets={k: v.copy() for k, v in self.node_sets.items()},
            surfaces={k: v.copy() for k, v in self.surfaces.items()},
        )
