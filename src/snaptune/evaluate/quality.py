"""Per-cell and per-component quality of a mesh: what ``snaptune quality`` reports.

Per component: number of cells, scaled Jacobian (mean, min, count of inverted cells,
i.e. scaled Jacobian <= 0), hex skew (mean, max), tetrahedra's minimum dihedral angle
(degrees) and, for hexahedral parts with a base surface, the through-thickness length of
the hex columns under the base faces (mean, min, max; mm).
"""

from __future__ import annotations

import numpy as np
import torch

from ..geometry.quality import hex_scaled_jacobian, hex_skew, tet_min_dihedral_angle, tet_scaled_jacobian
from ..mesh.columns import column_thickness, hex_columns
from ..mesh.core import Mesh


def cell_quality(mesh: Mesh) -> dict[str, np.ndarray]:
    """Per-cell ``scaled_jacobian`` (all cells), ``skew`` (hexes, NaN elsewhere) and
    ``min_dihedral`` (tetrahedra, NaN elsewhere), in global cell order."""
    n = mesh.n_cells
    out = {k: np.full(n, np.nan) for k in ("scaled_jacobian", "skew", "min_dihedral")}
    pts = torch.as_tensor(mesh.points)
    idx, conn = mesh.cells_of_type("hexahedron")
    if len(idx):
        corners = pts[torch.as_tensor(conn)]
        out["scaled_jacobian"][idx] = hex_scaled_jacobian(corners).numpy()
        out["skew"][idx] = hex_skew(corners).numpy()
    idx, conn = mesh.cells_of_type("tetra")
    if len(idx):
        corners = pts[torch.as_tensor(conn)]
        out["scaled_jacobian"][idx] = tet_scaled_jacobian(corners).numpy()
        out["min_dihedral"][idx] = tet_min_dihedral_angle(corners).numpy()
    return out


def _stats(values: np.ndarray, prefix: str, which=("mean", "min", "max")) -> dict[str, float]:
    values = values[np.isfinite(values)]
    if not values.size:
        return {}
    fns = {"mean": np.mean, "min": np.min, "max": np.max}
    return {f"{prefix}_{w}": float(fns[w](values)) for w in which}


def quality_report(mesh: Mesh) -> dict[str, dict[str, float]]:
    """{component name: metrics} plus an ``all`` entry over every cell."""
    q = cell_quality(mesh)
    report = {}
    for ci, comp in enumerate(mesh.components):
        sel = mesh.component == ci
        if not sel.any():
            continue
        entry: dict[str, float] = {"cells": int(sel.sum()), "kind": comp.kind}
        entry.update(_stats(q["scaled_jacobian"][sel], "scaled_jacobian", ("mean", "min")))
        entry["inverted"] = int(np.sum(q["scaled_jacobian"][sel] <= 0))
        entry.update(_stats(q["skew"][sel], "skew", ("mean", "max")))
        entry.update(_stats(q["min_dihedral"][sel], "min_dihedral_deg", ("mean", "min")))
        if len(comp.base_faces) and comp.base_faces.shape[1] == 4:
            entry.update(_stats(column_thickness(mesh.points, hex_columns(mesh, ci)), "thickness_mm"))
        report[comp.name] = entry
    everything = {"cells": mesh.n_cells, "inverted": int(np.sum(q["scaled_jacobian"] <= 0))}
    everything.update(_stats(q["scaled_jacobian"], "scaled_jacobian", ("mean", "min")))
    everything.update(_stats(q["skew"], "skew", ("mean", "max")))
    report["all"] = everything
    return report


def format_report(report: dict[str, dict[str, float]]) -> str:
    """Human-readable table of :func:`quality_report`."""
    cols = [
        ("cells", "cells", "{:d}"),
        ("SJ mean", "scaled_jacobian_mean", "{:.3f}"),
        ("SJ min", "scaled_jacobian_min", "{:.3f}"),
        ("inverted", "inverted", "{:d}"),
        ("skew mean", "skew_mean", "{:.3f}"),
        ("thick mean", "thickness_mm_mean", "{:.2f}"),
        ("thick min", "thickness_mm_min", "{:.2f}"),
        ("thick max", "thickness_mm_max", "{:.2f}"),
    ]
    rows = [["component"] + [c[0] for c in cols]]
    for name, entry in report.items():
        rows.append([name] + [fmt.format(entry[key]) if key in entry else "-" for _, key, fmt in cols])
    widths = [max(len(r[i]) for r in rows) for i in range(len(rows[0]))]
    lines = ["  ".join(cell.rjust(w) if i else cell.ljust(w) for i, (cell, w) in enumerate(zip(r, widths))) for r in rows]
    lines.insert(1, "  ".join("-" * w for w in widths))
    return "\n".join(lines) + "\n(thickness in mm: through-thickness length of the hex columns under the base surface)"
