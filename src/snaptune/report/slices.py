"""Orthogonal CT slices in patient orientation, whatever the stored axis order.

:func:`orthogonal_slices` resamples an image (trilinear, in world mm) on three planes through
a centre — axial (patient's right on the left, anterior up), coronal (superior up) and
sagittal (superior up, anterior left) — so that images stored with flipped or permuted axes
look the same. :func:`slice_panel` lays several images out row by row in a PNG.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import torch

from ..geometry.diffeo import sample
from ..geometry.grid import ImageGrid
from ..io.atomic import atomic_paths


def orthogonal_slices(image: np.ndarray, grid: ImageGrid, centre_mm, size_mm: float = 150.0, pixel_mm: float = 0.5):
    """Three (n, n) HU arrays (axial, coronal, sagittal) through ``centre_mm`` (world, LPS)."""
    n = int(round(size_mm / pixel_mm))
    t = (np.arange(n) - (n - 1) / 2.0) * pixel_mm
    a, b = np.meshgrid(t, t, indexing="ij")  # a: rows (down), b: columns (right)
    c = np.asarray(centre_mm, dtype=np.float64)
    planes = {
        # LPS: +x left, +y posterior, +z superior; radiological display conventions
        "axial": np.stack([b, a, 0 * a], -1),  # columns to patient left, rows to posterior
        "coronal": np.stack([b, 0 * a, -a], -1),  # columns to patient left, rows downwards
        "sagittal": np.stack([0 * a, b, -a], -1),  # columns to posterior, rows downwards
    }
    img = torch.as_tensor(image.astype(np.float32))[None, None]
    out = []
    for plane in planes.values():
        world = torch.as_tensor(plane.reshape(-1, 3) + c)
        vox = grid.world_to_voxel(world).float()
        inside = ((vox >= 0) & (vox <= torch.as_tensor(grid.voxel_size_xyz() - 1))).all(-1)
        values = sample(img, vox[None])[0, :, 0]
        values = torch.where(inside, values, torch.full_like(values, -1024.0))
        out.append(values.numpy().reshape(n, n))
    return out


def slice_panel(rows: list[tuple[str, list[np.ndarray]]], path: str | Path, window=(-200.0, 800.0)) -> Path:
    """PNG with one row per (title, [axial, coronal, sagittal]) entry; HU window (lo, hi)."""
    from PIL import Image, ImageDraw

    lo, hi = window
    tiles = []
    for title, slices in rows:
        row = np.concatenate([np.clip((s - lo) / (hi - lo), 0, 1) for s in slices], axis=1)
        tile = Image.fromarray((row * 255).astype(np.uint8)).convert("RGB")
        ImageDraw.Draw(tile).text((6, 4), title, fill=(255, 220, 0))
        tiles.append(tile)
    width = max(t.width for t in tiles)
    canvas = Image.new("RGB", (width, sum(t.height for t in tiles)))
    y = 0
    for t in tiles:
        canvas.paste(t, (0, y))
        y += t.height
    path = Path(path)
    with atomic_paths(path) as (tmp,):
        canvas.save(tmp, format="PNG")
    return path
