r"""Crop grids and control-point grids: the one place where world mm and voxels meet.

A :class:`ImageGrid` is a regular image grid in world space: voxel (i, j, k) — array index
order (z, y, x) = (D, H, W) — has its centre at

    world = origin + direction @ (spacing * [k, j, i])        (mm, LPS)

so ``voxel`` coordinates in this module are ordered (x, y, z) = (k, j, i) like ITK's
continuous indices. The network and the deformation work in voxel units of the crop;
everything outside works in world mm.

A :class:`ControlGrid` covers the crop with cubic B-spline control points every ``spacing``
voxels, plus one ring outside the image: control index c along an axis sits at voxel
coordinate (c - 1) * spacing, and there are floor((n - 1) / spacing) + 4 of them, enough for
the four-point support of every position in [0, n - 1]::

    control  c:   0     1     2     3   ...
    voxel   x:   -s     0     s    2s   ...        (s = spacing, in voxels)
                        |<-- image: 0 .. n-1 -->|
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import torch


@dataclass(frozen=True)
class ImageGrid:
    """Image grid: ``shape`` (D, H, W) voxels, ``spacing`` (x, y, z) mm, ``origin`` mm, ``direction``."""

    shape: tuple[int, int, int]
    spacing: tuple[float, float, float] = (1.25, 1.25, 1.25)
    origin: tuple[float, float, float] = (0.0, 0.0, 0.0)
    direction: tuple[tuple[float, ...], ...] = ((1.0, 0.0, 0.0), (0.0, 1.0, 0.0), (0.0, 0.0, 1.0))

    @classmethod
    def centred(cls, centre_mm, shape=(128, 128, 128), spacing=(1.25, 1.25, 1.25), direction=None) -> "ImageGrid":
        """Grid of ``shape`` voxels whose centre lies at ``centre_mm`` (world)."""
        direction = np.eye(3) if direction is None else np.asarray(direction, dtype=np.float64)
        half = (np.array(shape[::-1], dtype=np.float64) - 1.0) / 2.0 * np.asarray(spacing)
        origin = np.asarray(centre_mm, dtype=np.float64) - direction @ half
        return cls(tuple(int(s) for s in shape), tuple(map(float, spacing)), tuple(map(float, origin)), tuple(map(tuple, direction)))

    def _affine(self, like: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        m = torch.as_tensor(np.asarray(self.direction) * np.asarray(self.spacing)[None, :], dtype=like.dtype, device=like.device)
        return m, torch.as_tensor(self.origin, dtype=like.dtype, device=like.device)

    def voxel_to_world(self, voxel: torch.Tensor) -> torch.Tensor:
        """(…, 3) voxel coordinates (x, y, z) -> world mm."""
        m, o = self._affine(voxel)
        return voxel @ m.T + o

    def world_to_voxel(self, world: torch.Tensor) -> torch.Tensor:
        """(…, 3) world mm -> voxel coordinates (x, y, z)."""
        m, o = self._affine(world)
        return (world - o) @ torch.linalg.inv(m).T

    def voxel_size_xyz(self) -> np.ndarray:
        """Number of voxels along x, y, z."""
        return np.array(self.shape[::-1])


@dataclass(frozen=True)
class ControlGrid:
    """Cubic B-spline control points over a crop: ``spacing`` voxels apart, one ring outside."""

    image_shape: tuple[int, int, int]
    spacing: int = 3

    @property
    def shape(self) -> tuple[int, int, int]:
        """Control points per axis in array order (D, H, W)."""
        return tuple((n - 1) // self.spacing + 4 for n in self.image_shape)

    def zeros(self, batch: int = 1, dtype=torch.float32, device=None, requires_grad: bool = False) -> torch.Tensor:
        """Zero control values: (batch, 3, *shape), components (x, y, z) in voxels."""
        return torch.zeros((batch, 3, *self.shape), dtype=dtype, device=device, requires_grad=requires_grad)

    def positions(self) -> np.ndarray:
        """(*shape, 3) voxel coordinates (x, y, z) of the control points."""
        axes = [(np.arange(c) - 1.0) * self.spacing for c in self.shape]
        zz, yy, xx = np.meshgrid(*axes, indexing="ij")
        return np.stack([xx, yy, zz], axis=-1)
