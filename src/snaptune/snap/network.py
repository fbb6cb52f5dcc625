r"""Isensee-style residual 3-D U-Net whose outputs are sampled at the B-spline control points.

    input (B, 1, n, n, n) ──► stem ──► [residual block ×k, stride-2 down] × levels ──► bottleneck
                                         │ skip                                            │
    control values ◄── sample ◄── head ◄─┴── [up (transposed conv) + concat + block] ◄─────┘
                         ▲         ▲ deep supervision: coarser decoder levels have heads too
    affine parameters ◄── linear ◄── pool to 2³ ◄── bottleneck        (optional global head)

Residual block: conv3³ → InstanceNorm → LeakyReLU → (dropout) → conv3³ → InstanceNorm, plus
the (1×1×1-projected) input, → LeakyReLU. Every head is a 1×1×1 convolution to 3 channels
initialised to zero, so an untrained network predicts the identity deformation. A head's
dense output covers the crop; it is sampled (trilinear, border) at the control points'
normalised positions, so the control grid (46³ for the 160 mm crop) does not depend on the
network's input size.
"""

from __future__ import annotations

import torch
import torch.nn as nn
import torch.nn.functional as F


class ResidualBlock(nn.Module):
    def __init__(self, cin: int, cout: int, stride: int = 1, dropout: float = 0.0):
        super().__init__()
        self.conv1 = nn.Conv3d(cin, cout, 3, stride=stride, padding=1, bias=False)
        self.norm1 = nn.InstanceNorm3d(cout, affine=True)
        self.conv2 = nn.Conv3d(cout, cout, 3, padding=1, bias=False)
        self.norm2 = nn.InstanceNorm3d(cout, affine=True)
        self.drop = nn.Dropout3d(dropout) if dropout > 0 else nn.Identity()
        self.skip = (
            nn.Sequential(nn.Conv3d(cin, cout, 1, stride=stride, bias=False), nn.InstanceNorm3d(cout, affine=True))
            if (cin != cout or stride != 1)
            else nn.Identity()
        )

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        y = F.leaky_relu(self.norm1(self.conv1(x)), 0.01)
        y = self.norm2(self.conv2(self.drop(y)))
        return F.leaky_relu(y + self.skip(x), 0.01)


class ResidualUNet(nn.Module):
    """Residual encoder/decoder with skips: ``decode(encode(x))`` gives the decoder features, finest first.

    Shared by the snap network and the locator (:mod:`snaptune.locate.locator`)."""

    def __init__(self, widths: list[int], dropout: float = 0.0, stem_stride: int = 1):
        super().__init__()
        levels = len(widths)
        self.stem = ResidualBlock(1, widths[0], stride=stem_stride)
        self.down = nn.ModuleList(ResidualBlock(widths[i - 1], widths[i], stride=2, dropout=dropout) for i in range(1, levels))
        self.up = nn.ModuleList(nn.ConvTranspose3d(widths[i], widths[i - 1], 2, stride=2) for i in range(levels - 1, 0, -1))
        self.dec = nn.ModuleList(ResidualBlock(2 * widths[i - 1], widths[i - 1]) for i in range(levels - 1, 0, -1))

    def encode(self, image: torch.Tensor) -> list[torch.Tensor]:
        """Encoder features, finest first; the last is the bottleneck."""
        skips = [self.stem(image)]
        for block in self.down:
            skips.append(block(skips[-1]))
        return skips

    def decode(self, skips: list[torch.Tensor]) -> list[torch.Tensor]:
        """Decoder features, finest first, from :meth:`encode`'s output."""
        skips = list(skips)
        x = skips.pop()
        decoded = []
        for up, block in zip(self.up, self.dec):
            x = block(torch.cat([up(x), skips.pop()], dim=1))
            decoded.append(x)
        return decoded[::-1]


class SnapUNet(ResidualUNet):
    """U-Net predicting control-point values (B, 3, *control_shape) in crop voxels.

    ``affine=True`` adds a global head: the bottleneck, average-pooled to 2³ cells (so it still
    knows where things are), flattened, through one zero-initialised linear layer to 12 affine
    parameters (:func:`snaptune.geometry.affine.affine_from_params`).
    """

    def __init__(self, base: int = 16, levels: int = 5, dropout: float = 0.1, deep_supervision: int = 2, max_width: int = 320, affine: bool = False):
        widths = [min(base * 2**i, max_width) for i in range(levels)]
        super().__init__(widths, dropout)
        self.n_heads = min(1 + deep_supervision, levels - 1)
        self.heads = nn.ModuleList(nn.Conv3d(widths[i], 3, 1) for i in range(self.n_heads))
        for head in self.heads:
            nn.init.zeros_(head.weight)
            nn.init.zeros_(head.bias)
        self.affine = nn.Linear(8 * widths[-1], 12) if affine else None
        if self.affine is not None:
            nn.init.zeros_(self.affine.weight)
            nn.init.zeros_(self.affine.bias)

    def forward(self, image: torch.Tensor, control_shape: tuple[int, int, int], spacing: int, crop_size: int) -> tuple[list[torch.Tensor], torch.Tensor | None]:
        """(control values from the finest head first, then the deep-supervision heads; (B, 12) affine parameters or None)."""
        skips = self.encode(image)
        decoded = self.decode(skips)
        points = control_points_normalised(control_shape, spacing, crop_size, image.device, image.dtype)
        outs = []
        for k in range(self.n_heads):
            dense = self.heads[k](decoded[k])
            grid = points[None].expand(image.shape[0], *points.shape)
            values = F.grid_sample(dense, grid, mode="bilinear", padding_mode="border", align_corners=True)
            outs.append(values)
        affine = None if self.affine is None else self.affine(F.adaptive_avg_pool3d(skips[-1], 2).flatten(1))
        return outs, affine


def control_points_normalised(control_shape, spacing: int, crop_size: int, device=None, dtype=torch.float32) -> torch.Tensor:
    """(cd, ch, cw, 3) grid_sample coordinates of the control points over a crop of ``crop_size`` voxels."""
    axes = [((torch.arange(c, device=device, dtype=dtype) - 1.0) * spacing) / (crop_size - 1) * 2.0 - 1.0 for c in control_shape]
    zz, yy, xx = torch.meshgrid(*axes, indexing="ij")
    return torch.stack([xx, yy, zz], dim=-1)
