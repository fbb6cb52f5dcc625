"""The low-resolution overview of a whole scan that the locator network sees.

The overview grid has world (LPS) axes, ``spacing`` mm voxels (default 4 mm) and covers the
scan's world bounding box plus a margin of air, at least ``MIN_VOXELS`` per axis (the size of
the training patches: the network's instance normalisation sees the same share of air around
the body as in training — without it a tightly cropped scan is misread). The scan is box-averaged by an integer factor first (so that a
0.5 mm scan is not point-sampled at 4 mm), then sampled trilinearly; outside the scan is air.
Intensities are windowed [-1000, 1000] HU -> [0, 1] (lung, fat, tissue, contrast blood and
bone all stay distinguishable).
"""

from __future__ import annotations

import numpy as np
import torch
import torch.nn.functional as F

from ..geometry.grid import ImageGrid
from ..snap.preprocess import resample

OVERVIEW_SPACING = 4.0
OVERVIEW_WINDOW = (-1000.0, 1000.0)
MIN_VOXELS = 64
MARGIN_VOXELS = 4


def overview_grid(grid: ImageGrid, spacing: float = OVERVIEW_SPACING, min_voxels: int = MIN_VOXELS, margin: int = MARGIN_VOXELS) -> ImageGrid:
    """World-axis grid of ``spacing`` mm covering the scan on ``grid`` (+ ``margin`` voxels, >= ``min_voxels``)."""
    n = grid.voxel_size_xyz().astype(np.float64)
    corners = np.array([[cx, cy, cz] for cx in (-0.5, n[0] - 0.5) for cy in (-0.5, n[1] - 0.5) for cz in (-0.5, n[2] - 0.5)])
    world = grid.voxel_to_world(torch.as_tensor(corners)).numpy()
    lo, hi = world.min(axis=0), world.max(axis=0)
    size_xyz = np.maximum(np.ceil((hi - lo) / spacing).astype(int) + 2 * margin, min_voxels)
    return ImageGrid.centred((lo + hi) / 2.0, tuple(int(s) for s in size_xyz[::-1]), (spacing,) * 3)


def box_average(image: torch.Tensor, grid: ImageGrid, spacing: float) -> tuple[torch.Tensor, ImageGrid]:
    """Average k-voxel blocks per axis, k = round(spacing / (2 voxel size)), and the coarser grid."""
    k = tuple(max(1, int(round(spacing / (2.0 * s)))) for s in grid.spacing[::-1])  # (D, H, W) order
    if k == (1, 1, 1):
        return image, grid
    pooled = F.avg_pool3d(image[None, None].float(), kernel_size=k, stride=k)[0, 0]
    k_xyz = np.array(k[::-1], dtype=np.float64)
    offset = np.asarray(grid.direction) @ (np.asarray(grid.spacing) * (k_xyz - 1.0) / 2.0)
    coarse = ImageGrid(tuple(pooled.shape), tuple(np.asarray(grid.spacing) * k_xyz), tuple(np.asarray(grid.origin) + offset), grid.direction)
    return pooled, coarse


def window(hu: torch.Tensor) -> torch.Tensor:
    """[-1000, 1000] HU -> [0, 1]."""
    lo, hi = OVERVIEW_WINDOW
    return (hu.clamp(lo, hi) - lo) / (hi - lo)


def overview(image: np.ndarray | torch.Tensor, grid: ImageGrid, spacing: float = OVERVIEW_SPACING) -> tuple[torch.Tensor, ImageGrid]:
    """(overview (D, H, W) in HU, its grid) of a HU image on ``grid``; :func:`window` it for the network."""
    img = torch.as_tensor(np.asarray(image, dtype=np.float32)) if not torch.is_tensor(image) else image.float()
    pooled, coarse = box_average(img, grid, spacing)
    target = overview_grid(grid, spacing)
    return resample(pooled, coarse, target), target
