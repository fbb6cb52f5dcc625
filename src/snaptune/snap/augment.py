r"""Random diffeomorphic deformation for training augmentation, applied consistently.

A smooth stationary velocity field v (mm) lives on a coarse 32³ grid aligned with the crop
(5 mm voxels over 160 mm); phi = exp(v) and phi^-1 = exp(-v) come from scaling and squaring
on that grid (:mod:`snaptune.geometry.diffeo`). The image is pulled back, J(x) = I(phi(x)),
so a structure at y in I appears at phi^-1(y) in J: the label points move by phi^-1.
"""

from __future__ import annotations

import numpy as np
import torch
from scipy.ndimage import gaussian_filter

from ..geometry.diffeo import sample, scaling_and_squaring
from ..geometry.grid import ImageGrid

WARP_SHAPE = (32, 32, 32)


class RandomWarp:
    """phi and phi^-1 of one random field; both map (N, 3) world mm to world mm."""

    def __init__(self, rng: np.random.Generator, crop: ImageGrid, max_mm: float = 5.0, max_grad: float = 0.3):
        spacing = float(np.asarray(crop.spacing).mean()) * crop.shape[0] / WARP_SHAPE[0]
        self.grid = ImageGrid.centred(
            crop.voxel_to_world(torch.as_tensor((np.array(crop.shape) - 1) / 2.0, dtype=torch.float64)).numpy(),
            WARP_SHAPE, (spacing,) * 3, np.asarray(crop.direction),
        )
        v = np.stack([gaussian_filter(rng.normal(size=WARP_SHAPE), 3.0) for _ in range(3)])
        grad = max(np.abs(np.gradient(v[k], axis=a)).max() for k in range(3) for a in range(3))
        v *= min(max_mm / spacing / np.abs(v).max(), max_grad / grad)
        vel = torch.as_tensor(v[None], dtype=torch.float32)  # voxels of the warp grid
        self.forward_disp = scaling_and_squaring(vel, 6)
        self.inverse_disp = scaling_and_squaring(-vel, 6)
        self.spacing = spacing

    def _apply(self, disp: torch.Tensor, world: torch.Tensor) -> torch.Tensor:
        vox = self.grid.world_to_voxel(world.double()).float()
        d = sample(disp, vox[None])[0].double()  # warp-grid voxels, along the crop axes
        m = torch.as_tensor(np.asarray(self.grid.direction) * self.spacing)
        return world.double() + d @ m.T

    def forward(self, world: torch.Tensor) -> torch.Tensor:
        return self._apply(self.forward_disp, world)

    def inverse(self, world: torch.Tensor) -> torch.Tensor:
        return self._apply(self.inverse_disp, world)
