r"""Locator network and automatic region of interest: where is the aortic root?

The network (a small residual U-Net over the 4 mm overview, :mod:`.overview`) outputs one
logit per overview voxel; a spatial softmax turns it into a probability map p over the scan.
The root centre is the p-weighted mean of voxel centres within ``radius`` voxels, found by
mean shift from the most probable voxel x*, and the *confidence* is the probability mass there:

    c_{k+1} = sum_{|x - c_k| <= r} p(x) x / sum_{|x - c_k| <= r} p(x),   c_0 = x*,
    conf = sum_{|x - c| <= r} p(x).

A scan with no plausible heart gets :class:`NoHeartError` instead of a crop: the confidence
is below ``min_confidence`` (diffuse map: noise, a non-cardiac image) or the blood at the
found centre is not contrast-enhanced (median HU in a 6 mm ball below ``min_blood_hu``).
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np
import torch
import torch.nn as nn
import torch.nn.functional as F

from ..geometry.diffeo import identity_grid
from ..geometry.grid import ImageGrid
from ..models import checkpoint_file, shipped_model
from ..snap.network import ResidualUNet
from ..snap.preprocess import sample_world
from ..training import load_checkpoint
from .config import LocatorConfig
from .overview import overview, window

MIN_CONFIDENCE = 0.3
MIN_BLOOD_HU = 100.0
PEAK_RADIUS = 3  # overview voxels (12 mm at 4 mm)


class NoHeartError(ValueError):
    """The scan shows no plausible heart / aortic root (and why)."""


class LocatorNet(ResidualUNet):
    """Residual U-Net: (B, 1, D, H, W) overview -> (B, D, H, W) root-centre logits.

    The stem has stride 2 (features from twice the overview spacing, 8 mm); the logits are
    upsampled back to the overview grid (trilinear), where the soft peak gives sub-voxel centres.
    """

    def __init__(self, cfg: LocatorConfig):
        widths = [cfg.base_width * 2**i for i in range(cfg.levels)]
        super().__init__(widths, stem_stride=2)
        self.cfg = cfg
        self.head = nn.Conv3d(widths[0], 1, 1)

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        """Logits on the input's grid; the input is padded with air up to a multiple of 2^levels first."""
        size = x.shape[2:]
        m = 2**self.cfg.levels
        pad = [p for n in reversed(size) for p in (0, (-n) % m)]
        logits = F.interpolate(self.head(self.decode(self.encode(F.pad(x, pad)))[0]), scale_factor=2, mode="trilinear", align_corners=False)[:, 0]
        return logits[:, : size[0], : size[1], : size[2]]


@dataclass
class Localisation:
    centre_mm: np.ndarray  # (3,) world mm (LPS)
    confidence: float  # probability mass near the peak, 0..1
    blood_hu: float  # median HU within 6 mm of the centre

    def as_dict(self) -> dict:
        return {"centre_mm": [round(float(c), 3) for c in self.centre_mm], "confidence": round(self.confidence, 4), "blood_hu": round(self.blood_hu, 1)}


def peak_centre(logits: torch.Tensor, radius: int = PEAK_RADIUS, iterations: int = 5) -> tuple[torch.Tensor, torch.Tensor]:
    """((B, 3) voxel (x, y, z) centres, (B,) confidences) of (B, D, H, W) logits (see module doc).

    Starting at the most probable voxel, the ball is re-centred on its p-weighted mean
    ``iterations`` times (mean shift), which removes the pull towards the voxel grid."""
    b = logits.shape[0]
    p = torch.softmax(logits.reshape(b, -1), dim=1).reshape(logits.shape)
    vox = identity_grid(logits.shape[1:], p.dtype).to(p.device)  # (D, H, W, 3) (x, y, z)
    centre = vox.reshape(-1, 3)[p.reshape(b, -1).argmax(dim=1)]  # (B, 3)
    for _ in range(iterations + 1):
        near = ((vox[None] - centre[:, None, None, None]).norm(dim=-1) <= radius).to(p.dtype)
        mass = (p * near).flatten(1).sum(1)
        centre = (p[..., None] * near[..., None] * vox[None]).flatten(1, 3).sum(1) / mass.clamp_min(1e-12)[:, None]
    return centre, mass


def predict_centre(net: LocatorNet, hu: torch.Tensor, grid: ImageGrid) -> tuple[np.ndarray, float]:
    """(root centre, world mm; confidence) of an overview (D, H, W) in HU on ``grid``."""
    device = next(net.parameters()).device
    with torch.no_grad():
        centre_vox, conf = peak_centre(net(window(hu)[None, None].to(device)))
    return grid.voxel_to_world(centre_vox[0].double().cpu()).numpy(), float(conf[0])


def load_locator(path: str | Path | None = None, device: str = "cpu") -> LocatorNet:
    """The locator network from ``path`` (checkpoint or folder with model.pt), else the shipped one."""
    path = checkpoint_file(shipped_model("locator") if path is None else path)
    state = load_checkpoint(path, "locator model")
    if state.get("kind") != "locator":
        raise ValueError(f"{path} is not a snaptune locator checkpoint")
    net = LocatorNet(LocatorConfig(**state["config"]))
    net.load_state_dict(state["model"])
    return net.to(device).eval()


def blood_hu(image, grid: ImageGrid, centre_mm, radius_mm: float = 6.0) -> float:
    """Median HU of the scan within ``radius_mm`` of ``centre_mm`` (1 mm sampling)."""
    r = int(radius_mm)
    offs = np.stack(np.meshgrid(*[np.arange(-r, r + 1.0)] * 3, indexing="ij"), -1).reshape(-1, 3)
    offs = offs[np.linalg.norm(offs, axis=1) <= radius_mm]
    return float(sample_world(image, grid, torch.as_tensor(np.asarray(centre_mm) + offs)).median())


def locate_root(
    image: np.ndarray | torch.Tensor,
    grid: ImageGrid,
    net: LocatorNet | None = None,
    min_confidence: float = MIN_CONFIDENCE,
    min_blood_hu: float = MIN_BLOOD_HU,
) -> Localisation:
    """Aortic-root centre (world mm) of a HU scan; :class:`NoHeartError` if there is no plausible one."""
    net = load_locator() if net is None else net
    centre, conf = predict_centre(net, *overview(image, grid, net.cfg.spacing_mm))
    found = Localisation(centre, conf, blood_hu(image, grid, centre))
    where = f"at {np.round(centre, 1).tolist()} mm"
    if found.confidence < min_confidence:
        raise NoHeartError(
            f"no plausible aortic root found (locator confidence {found.confidence:.2f} < {min_confidence:.2f} {where}); "
            "is this a contrast-enhanced cardiac CT? pass --center X Y Z to place the crop yourself"
        )
    if found.blood_hu < min_blood_hu:
        raise NoHeartError(
            f"no contrast-enhanced blood at the found root centre {where} (median {found.blood_hu:.0f} HU < {min_blood_hu:.0f}); "
            "is this an arterial-phase CTA? pass --center X Y Z to place the crop yourself"
        )
    return found
