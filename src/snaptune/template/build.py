"""Build the hexahedral aortic-root template from :class:`TemplateParams`.

The model is one conforming mesh (shared nodes, no ties):

* **aorta** — a structured (row j, column i, layer k) hex grid of the wall. Rows run
  around the circumference; one group of rows follows the *crown* (the leaflet attachment
  line) exactly, so that every leaflet shares nodes with the wall along its attachment. The
  remaining rows are placed by cubic Hermite interpolation along each column in the
  unrolled (arc length, height) plane, leaving the crown rows along their normal. Layers are offsets along the lumen normal.
* **leaflet_k** — a polar (ring m, column i, layer l) grid about a point near the axis; its
  outer ring *is* the wall's crown rows, its inner ring and side columns form the free
  edge. Closed (coapting) configuration: free edges of neighbours run parallel at a small
  gap and meet near the axis at the coaptation height.
* **lv** — a tube below the root base, flaring as r = r_a + (r_lv - r_a)(d/L)² and bending
  uniformly by ``lv_tilt`` towards +x; its top ring shares the wall's
  bottom row (all wall layers) and continues outwards to the LV wall thickness.

Base surfaces: aortic lumen (faces not covered by leaflets), LV endocardium, and the
*ventricular* side of each leaflet. Thickness direction per cell: the mean of the cell's
through-thickness edges, normalised.
"""

from __future__ import annotations

import numpy as np

from ..mesh.core import CellBlock, Component, Mesh
from ..mesh.topology import boundary_faces
from .params import TemplateParams
from .shape import RootShape


def hex_cells(ids: np.ndarray) -> np.ndarray:
    """Hex connectivity of a structured (A+1, B+1, C+1) node-id block -> (A·B·C, 8).

    Axis order (a, b, c) must be right-handed in space: corner 0 = (a, b, c),
    1 = (a+1, b, c), 2 = (a+1, b+1, c), 3 = (a, b+1, c), 4..7 the same at c+1.
    """
    corners = [
        ids[:-1, :-1, :-1], ids[1:, :-1, :-1], ids[1:, 1:, :-1], ids[:-1, 1:, :-1],
        ids[:-1, :-1, 1:], ids[1:, :-1, 1:], ids[1:, 1:, 1:], ids[:-1, 1:, 1:],
    ]
    return np.stack([c.reshape(-1) for c in corners], axis=1)


#: length of the Hermite end tangents of wall columns, as a fraction of the column height
HERMITE_TANGENT = 0.4


def _unit(v: np.ndarray) -> np.ndarray:
    return v / np.linalg.norm(v, axis=-1, keepdims=True)


class _Points:
    """Growing point list handing out node ids."""

    def __init__(self) -> None:
        self.chunks: list[np.ndarray] = []
        self.n = 0

    def add(self, xyz: np.ndarray) -> np.ndarray:
        xyz = np.asarray(xyz, dtype=np.float64)
        ids = np.arange(self.n, self.n + xyz[..., 0].size).reshape(xyz.shape[:-1])
        self.chunks.append(xyz.reshape(-1, 3))
        self.n += xyz[..., 0].size
        return ids

    def array(self) -> np.ndarray:
        return np.concatenate(self.chunks)


def column_angles(shape: RootShape, arc_cells: int) -> np.ndarray:
    """Wall column angles: per sector a narrow gap cell at the commissure, then the leaflet."""
    gap = shape.p.coaptation_gap / shape.r_annulus
    u = np.linspace(0.0, 1.0, arc_cells + 1)
    cols = [c + gap / 2 + u * (shape.sector - gap) for c in shape.commissures]
    return np.concatenate(cols)


def _wall_grid(shape: RootShape, res, theta_cols: np.ndarray):
    """(theta, z) of every lumen node (rows, cols) and the row index of the crown."""
    p = shape.p
    L = res.leaflet_layers
    jc = res.rows_below_crown
    js = jc + L + res.rows_above_crown
    n_rows = js + res.rows_ascending + 1
    n_cols = len(theta_cols)
    r_ref = shape.r_annulus
    s = np.zeros((n_rows, n_cols))
    z = np.zeros((n_rows, n_cols))

    s0 = theta_cols * r_ref
    # root base (LV junction) and ascending aorta: horizontal rows
    s[0], z[0] = s0, -p.root_base_height
    zs = p.sinus_height + np.linspace(0.0, p.ascending_length, res.rows_ascending + 1)
    s[js:], z[js:] = s0, zs[:, None]
    # crown rows: the attachment line and its offsets by the leaflet thickness along the
    # in-surface normal of the line (so the leaflet's base cells are right-angled)
    zc = shape.crown(theta_cols)
    r_loc = shape.radius(theta_cols, zc)
    ds = np.mod(np.roll(theta_cols, -1) - np.roll(theta_cols, 1), 2 * np.pi) * r_loc
    dz = np.roll(zc, -1) - np.roll(zc, 1)
    tan = _unit(np.stack([ds, dz], axis=-1))
    normal = np.stack([-tan[:, 1], tan[:, 0]], axis=-1)
    for layer in range(L + 1):
        off = p.leaflet_thickness * layer / L
        s[jc + layer] = (theta_cols + off * normal[:, 0] / r_loc) * r_ref
        z[jc + layer] = zc + off * normal[:, 1]
    # between fixed rows: cubic Hermite columns that leave the crown rows along their
    # normal and reach the horizontal rows vertically (near-orthogonal cells both ends)
    n_s, n_z = normal[:, 0] * r_ref / r_loc, normal[:, 1]
    # the two columns bounding each commissure gap stay vertical so they cannot cross
    n_arc1 = len(theta_cols) // shape.n
    edge = (np.arange(len(theta_cols)) % n_arc1 == 0) | (np.arange(len(theta_cols)) % n_arc1 == n_arc1 - 1)
    n_s = np.where(edge, 0.0, n_s)
    for lo, hi, crown_at_hi in ((0, jc, True), (jc + L, js, False)):
        t = ((np.arange(lo, hi + 1) - lo) / (hi - lo))[:, None]
        h = np.abs(z[hi] - z[lo]) * HERMITE_TANGENT
        tan_lo = np.stack([np.zeros_like(h), h]) if crown_at_hi else np.stack([n_s * h, n_z * h])
        tan_hi = np.stack([n_s * h, n_z * h]) if crown_at_hi else np.stack([np.zeros_like(h), h])
        h00, h10, h01, h11 = 2 * t**3 - 3 * t**2 + 1, t**3 - 2 * t**2 + t, -2 * t**3 + 3 * t**2, t**3 - t**2
        s[lo : hi + 1] = h00 * s[lo] + h10 * tan_lo[0] + h01 * s[hi] + h11 * tan_hi[0]
        z[lo : hi + 1] = h00 * z[lo] + h10 * tan_lo[1] + h01 * z[hi] + h11 * tan_hi[1]
    return s / r_ref, z, jc


def build_template(params: TemplateParams | None = None) -> Mesh:
    """Generate the template mesh (deterministic: the same parameters give the same mesh)."""
    p = params or TemplateParams()
    res = p.cells()
    shape = RootShape(p)
    pts = _Points()
    n_leaf, n_arc, n_rad, L = p.n_leaflets, res.leaflet_arc_cells, res.leaflet_radial_cells, res.leaflet_layers

    # ---------------------------------------------------------------- aortic wall
    theta_cols = column_angles(shape, n_arc)
    theta, z, jc = _wall_grid(shape, res, theta_cols)
    lumen = shape.lumen_point(theta, z)
    normal = shape.lumen_normal(theta, z)
    kw = res.wall_layers
    depth_w = p.wall_thickness * np.arange(kw + 1) / kw
    wall_xyz = lumen[:, :, None, :] + depth_w[None, None, :, None] * normal[:, :, None, :]
    wall_ids = pts.add(wall_xyz)  # (rows, cols, layers)
    # periodic in columns: append the first column; block axes (layer=r, column=theta, row=z)
    wall_block = np.concatenate([wall_ids, wall_ids[:, :1]], axis=1).transpose(2, 1, 0)
    cells = [hex_cells(wall_block)]
    comp = [np.zeros(len(cells[0]), dtype=np.int32)]
    thick_pairs = [[(0, 1), (3, 2), (4, 5), (7, 6)]]

    # ---------------------------------------------------------------- leaflets
    e = (p.coaptation_gap / 2.0) / np.sin(np.pi / n_leaf)
    attach_sets = {}
    vent_node_sets = []
    for k in range(n_leaf):
        cols = k * (n_arc + 1) + np.arange(n_arc + 1)
        mid = shape.commissures[k] + shape.sector / 2.0
        apex = e * np.array([np.cos(mid), np.sin(mid)])
        w = lumen[jc, cols]  # (n_arc+1, 3) attachment points
        radial = _unit(w[:, :2] - apex)
        a = apex + p.free_edge_inset * radial
        rho = np.linspace(0.0, 1.0, n_rad + 1)[:, None]
        xy = a[None] + rho[..., None] * (w[None, :, :2] - a[None])
        zl = p.coaptation_height + (w[None, :, 2] - p.coaptation_height) * (1.0 - (1.0 - rho**2) ** p.leaflet_billow)
        surf = np.concatenate([xy, zl[..., None]], axis=-1)  # (n_rad+1, n_arc+1, 3) ventricular side
        d_rho = np.gradient(surf, axis=0)
        d_phi = np.gradient(surf, axis=1)
        n = _unit(np.cross(d_rho, d_phi))
        layers = p.leaflet_thickness * np.arange(L + 1) / L
        inner = surf[:-1, :, None, :] + layers[None, None, :, None] * n[:-1, :, None, :]
        inner_ids = pts.add(inner)  # (n_rad, n_arc+1, L+1)
        ring_ids = wall_ids[jc : jc + L + 1, cols, 0].T[None]  # (1, n_arc+1, L+1)
        leaf_ids = np.concatenate([inner_ids, ring_ids], axis=0)  # axes (rho, phi, thickness)
        c = hex_cells(leaf_ids)
        cells.append(c)
        comp.append(np.full(len(c), 1 + k, dtype=np.int32))
        thick_pairs.append([(0, 4), (1, 5), (2, 6), (3, 7)])
        attach_sets[f"leaflet_{k + 1}_attachment"] = ring_ids.reshape(-1)
        vent_node_sets.append(leaf_ids[:, :, 0].reshape(-1))

    # ---------------------------------------------------------------- LV myocardium
    nl, kx = res.rows_lv, res.lv_extra_layers
    u = np.linspace(0.0, 1.0, nl + 1)
    tilt = np.deg2rad(p.lv_tilt) * u
    axis = np.stack([np.sin(tilt), np.zeros_like(tilt), -np.cos(tilt)], axis=-1)
    step = np.diff(u)[:, None] * 0.5 * (axis[1:] + axis[:-1]) * p.lv_length
    centre = np.concatenate([np.zeros((1, 3)), np.cumsum(step, axis=0)]) + np.array([0.0, 0.0, -p.root_base_height])
    e1 = np.stack([np.cos(tilt), np.zeros_like(tilt), np.sin(tilt)], axis=-1)
    e2 = np.broadcast_to(np.array([0.0, 1.0, 0.0]), e1.shape)
    r_endo = shape.r_annulus + (p.lv_diameter / 2.0 - shape.r_annulus) * u**2
    ct, st = np.cos(theta_cols), np.sin(theta_cols)
    radial = ct[None, :, None] * e1[:, None, :] + st[None, :, None] * e2[:, None, :]  # (rows, cols, 3)
    endo = centre[:, None, :] + r_endo[:, None, None] * radial
    d_u = np.gradient(endo, axis=0)
    d_t = (np.roll(endo, -1, axis=1) - np.roll(endo, 1, axis=1))
    n_lv = _unit(np.cross(d_t, d_u))
    n_lv *= np.sign((n_lv * radial).sum(-1, keepdims=True))
    n_lv[0] = radial[0]  # the top ring joins the wall's (radial) bottom row
    depth_lv = np.concatenate([depth_w, p.wall_thickness + (p.lv_wall_thickness - p.wall_thickness) * np.arange(1, kx + 1) / kx])
    lv_xyz = endo[:, :, None, :] + depth_lv[None, None, :, None] * n_lv[:, :, None, :]
    lv_ids = np.empty(lv_xyz.shape[:-1], dtype=np.int64)
    lv_ids[0, :, : kw + 1] = wall_ids[0]
    lv_ids[0, :, kw + 1 :] = pts.add(lv_xyz[0, :, kw + 1 :])
    lv_ids[1:] = pts.add(lv_xyz[1:])
    # block axes (column=theta, layer=r, row=down) are right-handed
    lv_block = np.concatenate([lv_ids, lv_ids[:, :1]], axis=1).transpose(1, 2, 0)
    c = hex_cells(lv_block)
    cells.append(c)
    comp.append(np.full(len(c), n_leaf + 1, dtype=np.int32))
    thick_pairs.append([(0, 3), (1, 2), (4, 7), (5, 6)])

    # ---------------------------------------------------------------- assembly
    points = pts.array()
    hexes = np.concatenate(cells)
    names = ["aorta"] + [f"leaflet_{k + 1}" for k in range(n_leaf)] + ["lv"]
    mesh = Mesh(
        points=points,
        blocks=[CellBlock("hexahedron", hexes)],
        component=np.concatenate(comp),
        components=[Component(name) for name in names],
        thickness_dir=np.concatenate([_edge_direction(points, c, pairs) for c, pairs in zip(cells, thick_pairs)]),
        node_sets={
            "aorta_distal_ring": wall_ids[-1].reshape(-1),
            "lv_base_ring": lv_ids[-1].reshape(-1),
            **attach_sets,
        },
    )
    _assign_surfaces(
        mesh,
        {
            "aorta": wall_ids[:, :, 0].reshape(-1),
            **{f"leaflet_{k + 1}": v for k, v in enumerate(vent_node_sets)},
            "lv": lv_ids[:, :, 0].reshape(-1),
        },
    )
    return mesh


def _edge_direction(xyz: np.ndarray, cells: np.ndarray, pairs) -> np.ndarray:
    """Unit mean of the given (from, to) corner edges of each cell: its thickness direction."""
    v = sum(xyz[cells[:, b]] - xyz[cells[:, a]] for a, b in pairs)
    return _unit(v)


def _assign_surfaces(mesh: Mesh, base_nodes: dict[str, np.ndarray]) -> None:
    """Base faces per component and element surfaces for loads, from the outer boundary.

    A face belongs to a component's base surface when it lies on the boundary of the whole
    model, its cell is in the component and all its nodes are in that component's base node
    layer (lumen, endocardium, ventricular side). Faces shared by two parts are interior and
    therefore never part of a base surface.
    """
    cell, face, nodes = boundary_faces(mesh)[4]
    for ci, comp in enumerate(mesh.components):
        layer = np.zeros(mesh.n_points, dtype=bool)
        layer[base_nodes[comp.name]] = True
        keep = (mesh.component[cell] == ci) & layer[nodes].all(axis=1)
        comp.base_faces = nodes[keep]
        label = {"aorta": "aorta_lumen", "lv": "lv_endocardium"}.get(comp.name, f"{comp.name}_ventricular")
        mesh.surfaces[label] = np.stack([cell[keep], face[keep]], axis=1)
