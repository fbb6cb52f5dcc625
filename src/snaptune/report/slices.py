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


#: display frames (row direction, column direction) in LPS (+x left, +y posterior, +z superior),
#: radiological conventions: axial columns to the patient's left, rows to posterior; coronal and
#: sagittal rows downwards, columns to the left / to posterior.
PLANES = {
    "axial": ((0.0, 1.0, 0.0), (1.0, 0.0, 0.0)),
    "coronal": ((0.0, 0.0, -1.0), (1.0, 0.0, 0.0)),
    "sagittal": ((0.0, 0.0, -1.0), (0.0, 1.0, 0.0)),
}


def orthogonal_slices(image: np.ndarray, grid: ImageGrid, centre_mm, size_mm: float = 150.0, pixel_mm: float = 0.5):
    """Three (n, n) HU arrays (axial, coronal, sagittal) through ``centre_mm`` (world, LPS)."""
    n = int(round(size_mm / pixel_mm))
    t = (np.arange(n) - (n - 1) / 2.0) * pixel_mm
    a, b = np.meshgrid(t, t, indexing="ij")  # a: rows (down), b: columns (right)
    c = np.asarray(centre_mm, dtype=np.float64)
    img = torch.as_tensor(image.astype(np.float32))[None, None]
    out = []
    for row_dir, col_dir in PLANES.values():
        world = torch.as_tensor(a.reshape(-1, 1) * np.asarray(row_dir) + b.reshape(-1, 1) * np.asarray(col_dir) + c)
        vox = grid.world_to_voxel(world).float()
        inside = ((vox >= 0) & (vox <= torch.as_tensor(grid.voxel_size_xyz() - 1))).all(-1)
        values = sample(img, vox[None])[0, :, 0]
        values = torch.where(inside, values, torch.full_like(values, -1024.0))
        out.append(values.numpy().reshape(n, n))
    return out


def section_segments(points: np.ndarray, triangles: np.ndarray, centre_mm, plane: str, size_mm: float = 150.0, pixel_mm: float = 0.5) -> np.ndarray:
    """(k, 2, 2) pixel coordinates (column, row) of the segments where a triangle surface cuts a slice.

    The slice is the ``plane`` of :func:`orthogonal_slices` through ``centre_mm``; each triangle
    whose vertices lie on both sides contributes the segment between its two edge crossings
    (linear interpolation of the signed distances)."""
    row_dir, col_dir = (np.asarray(v) for v in PLANES[plane])
    normal = np.cross(row_dir, col_dir)
    rel = np.asarray(points, dtype=np.float64) - np.asarray(centre_mm, dtype=np.float64)
    d = rel @ normal
    d = np.where(d == 0.0, 1e-9, d)
    tri = np.asarray(triangles)
    s = np.sign(d[tri])
    cut = tri[(s.min(1) < 0) & (s.max(1) > 0)]
    ends = []
    for i, j in ((0, 1), (1, 2), (2, 0)):
        a, b = cut[:, i], cut[:, j]
        crosses = np.sign(d[a]) != np.sign(d[b])
        t = np.where(crosses, d[a] / np.where(crosses, d[a] - d[b], 1.0), 0.0)
        p = rel[a] + t[:, None] * (rel[b] - rel[a])
        ends.append((crosses, p))
    # exactly two of the three edges cross: take them in order
    mask = np.stack([e[0] for e in ends], 1)
    pts = np.stack([e[1] for e in ends], 1)  # (k, 3 edges, 3)
    order = np.argsort(~mask, axis=1, kind="stable")[:, :2]
    seg = np.take_along_axis(pts, order[..., None], axis=1)  # (k, 2, 3)
    n = int(round(size_mm / pixel_mm))
    half = (n - 1) / 2.0
    return np.stack([seg @ col_dir / pixel_mm + half, seg @ row_dir / pixel_mm + half], -1)


def slice_panel(rows: list[tuple], path: str | Path, window=(-200.0, 800.0)) -> Path:
    """PNG with one row per (title, [axial, coronal, sagittal]) or (title, slices, overlays) entry.

    ``overlays``: one list per slice of ((k, 2, 2) segments in pixels, (r, g, b)) drawn as lines
    (contours from :func:`section_segments`, boxes). HU window (lo, hi)."""
    from PIL import Image, ImageDraw

    lo, hi = window
    tiles = []
    for title, slices, *extra in rows:
        row = np.concatenate([np.clip((s - lo) / (hi - lo), 0, 1) for s in slices], axis=1)
        tile = Image.fromarray((row * 255).astype(np.uint8)).convert("RGB")
        draw = ImageDraw.Draw(tile)
        for k, layers in enumerate(extra[0] if extra else []):
            shift = sum(s.shape[1] for s in slices[:k])
            for segments, colour in layers:
                for (x0, y0), (x1, y1) in segments:
                    draw.line([(x0 + shift, y0), (x1 + shift, y1)], fill=colour, width=2)
        draw.text((6, 4), title, fill=(255, 220, 0))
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
