"""Preprocessing for the snap network: crop grid, resampling in world mm, HU normalisation.

The network sees a cube of ``size``³ voxels at ``spacing`` mm (paper: 128³ at 1.25 mm =
160 mm) whose axes are the world (LPS) axes, optionally rotated (augmentation). Resampling
maps every crop voxel centre to world mm and samples the CT there (trilinear; outside the
scan: air, -1024 HU), whatever the scan's spacing and stored axis orientation.
Intensities are clipped to [-158, 864] HU and scaled to [0, 1].
"""

from __future__ import annotations

import numpy as np
import torch

from ..geometry.diffeo import identity_grid, sample
from ..geometry.grid import ImageGrid

HU_RANGE = (-158.0, 864.0)
AIR_HU = -1024.0


def crop_grid(centre_mm, size: int = 128, spacing: float = 1.25, rotation: np.ndarray | None = None) -> ImageGrid:
    """Cubic crop of ``size``³ voxels at ``spacing`` mm centred on ``centre_mm`` (world)."""
    return ImageGrid.centred(centre_mm, (size, size, size), (spacing, spacing, spacing), rotation)


def sample_world(image: np.ndarray | torch.Tensor, source: ImageGrid, world: torch.Tensor) -> torch.Tensor:
    """HU at (N, 3) world points (trilinear; air outside the scan): (N,) float32."""
    img = torch.as_tensor(np.asarray(image, dtype=np.float32) if not torch.is_tensor(image) else image.float())
    vox = source.world_to_voxel(world.double())
    limit = torch.as_tensor(source.voxel_size_xyz() - 1, dtype=vox.dtype)
    inside = ((vox >= -0.5) & (vox <= limit + 0.5)).all(-1)
    values = sample(img[None, None], vox.float()[None])[0, :, 0]
    return torch.where(inside, values, torch.full_like(values, AIR_HU))


def resample(image: np.ndarray | torch.Tensor, source: ImageGrid, target: ImageGrid, warp=None) -> torch.Tensor:
    """HU image on ``source`` resampled onto ``target``: (D, H, W) float32 tensor.

    ``warp`` (optional) maps (N, 3) world points to the world points to sample instead
    (augmentation: the pulled-back image J(x) = I(warp(x))).
    """
    world = target.voxel_to_world(identity_grid(target.shape, torch.float64).reshape(-1, 3))
    if warp is not None:
        world = warp(world)
    return sample_world(image, source, world).reshape(target.shape)


def normalise(hu: torch.Tensor) -> torch.Tensor:
    """Clip to [-158, 864] HU and scale to [0, 1]."""
    lo, hi = HU_RANGE
    return (hu.clamp(lo, hi) - lo) / (hi - lo)
