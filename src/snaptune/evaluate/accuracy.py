r"""Accuracy metrics of a predicted mesh (what the paper's tables report), in mm.

* CD: symmetric chamfer distance with *unsquared* distances between predicted and label
  base-surface points, (mean_p min_l |p - l| + mean_l min_p |l - p|) / 2, per class and mean;
* HD: Hausdorff distance, max of both directed distances, per class and mean;
* thickness error: for the thin parts (aortic wall, leaflets), the mean absolute difference
  between the through-thickness length of the hex columns under each base face in the
  prediction and in the template (see :mod:`snaptune.mesh.columns`).
"""

from __future__ import annotations

from collections.abc import Mapping

import numpy as np
import torch

from ..geometry.distance import chamfer, hausdorff
from ..mesh.columns import column_thickness, hex_columns
from ..mesh.core import Mesh

THIN_PARTS = ("aorta", "leaflet")


def surface_distances(pred: Mapping[str, np.ndarray], label: Mapping[str, np.ndarray]) -> dict[str, dict[str, float]]:
    """{class: {"cd": mm, "hd": mm}} for the classes in both, plus "mean" over them."""
    classes = [c for c in pred if c in label]
    if not classes:
        raise ValueError(f"no class in common between prediction {sorted(pred)} and labels {sorted(label)}")
    out = {}
    for c in classes:
        p = torch.as_tensor(np.asarray(pred[c], dtype=np.float64))
        q = torch.as_tensor(np.asarray(label[c], dtype=np.float64))
        out[c] = {"cd": float(chamfer(p, q, squared=False)), "hd": float(hausdorff(p, q))}
    out["mean"] = {k: float(np.mean([out[c][k] for c in classes])) for k in ("cd", "hd")}
    return out


def thickness_error(pred_points: np.ndarray, template: Mesh) -> dict[str, float]:
    """{part: mean |thickness_pred - thickness_template|} for thin parts, plus "mean" (mm)."""
    out = {}
    for ci, comp in enumerate(template.components):
        if not comp.name.startswith(THIN_PARTS) or not len(comp.base_faces):
            continue
        cols = hex_columns(template, ci)
        out[comp.name] = float(np.mean(np.abs(column_thickness(pred_points, cols) - column_thickness(template.points, cols))))
    if out:
        out["mean"] = float(np.mean(list(out.values())))
    return out
