"""Training data for snap: cases in the dataset layout, crops with augmentation.

Each draw picks a crop centred on the labels' bounding box plus Gaussian jitter, with a small
random rotation and isotropic scaling, resamples the CT onto it at the network's input size
(world-mm resampling: any spacing, any stored orientation), normalises HU to [0, 1] and
randomises intensities (contrast, brightness, gamma, noise, blur, smooth bias field); with
probability 0.9 (config) a random diffeomorphic warp deforms image and labels together. Labels
stay in world mm; the crop grid carries the geometry, so image and labels stay consistent.
"""

from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import torch
from scipy.ndimage import gaussian_filter

from ..geometry.grid import ImageGrid
from ..io.dataset import DatasetError, list_cases, read_case, root_centre
from ..io.image import read_image
from ..phantom.anatomy import rotation_matrix
from .config import TrainConfig
from .augment import RandomWarp
from .preprocess import normalise, resample


@dataclass
class TrainingCase:
    name: str
    image: torch.Tensor  # (D, H, W) HU
    grid: ImageGrid
    labels: dict[str, torch.Tensor]  # world mm
    centre: np.ndarray  # label bounding-box centre (world mm)


def load_cases(root: str | Path) -> list[TrainingCase]:
    """Every case of a dataset folder, images in memory."""
    cases = []
    for folder in list_cases(root):
        case = read_case(folder)
        image, grid = read_image(case.image)
        centre = root_centre(case.labels)
        labels = {k: torch.as_tensor(v, dtype=torch.float32) for k, v in case.labels.items()}
        cases.append(TrainingCase(folder.name, torch.as_tensor(image.astype(np.float32)), grid, labels, centre))
    if not cases:
        raise DatasetError(f"{root} holds no case folders (see docs/data-format.md)")
    return cases


def split(names: list[str], root: str | Path, fraction: float, seed: int) -> tuple[list[str], list[str]]:
    """(train, val) names: from ``root/split.json`` ({"train": [...], "val": [...]}) if present, else by seed."""
    path = Path(root) / "split.json"
    if path.is_file():
        spec = json.loads(path.read_text())
        missing = [n for n in spec.get("train", []) + spec.get("val", []) if n not in names]
        if missing:
            raise DatasetError(f"{path} names cases that do not exist: {missing[:5]}")
        return list(spec["train"]), list(spec.get("val", []))
    order = np.random.default_rng(seed).permutation(len(names))
    n_val = int(round(fraction * len(names))) if len(names) > 1 else 0
    val = sorted(names[i] for i in order[:n_val])
    return sorted(n for n in names if n not in val), val


def draw_crop(case: TrainingCase, cfg: TrainConfig, rng: np.random.Generator | None, reference_spacing: float):
    """(network input (1, 1, n, n, n), reference crop grid, labels in world mm) for one case.

    ``rng=None``: no augmentation. With probability ``deform_probability`` a random
    diffeomorphic warp deforms image and labels consistently (:mod:`.augment`).
    """
    centre, rotation, scale = case.centre, np.eye(3), 1.0
    if rng is not None:
        centre = centre + rng.normal(0.0, cfg.jitter_mm, 3)
        rotation = rotation_matrix(rng.uniform(-cfg.rotation_deg, cfg.rotation_deg, 3))
        scale = 1.0 + rng.uniform(-cfg.scale, cfg.scale)
    size = cfg.input_size
    spacing = cfg.crop_mm * scale / size
    grid_in = ImageGrid.centred(centre, (size,) * 3, (spacing,) * 3, rotation)
    ref = ImageGrid.centred(centre, (128,) * 3, (reference_spacing * scale,) * 3, rotation)
    labels = case.labels
    warp = None
    if rng is not None and rng.random() < cfg.deform_probability:
        warp = RandomWarp(rng, ref, cfg.deform_mm)
        labels = {k: warp.inverse(v).float() for k, v in labels.items()}
    x = normalise(resample(case.image, case.grid, grid_in, warp.forward if warp else None))
    if rng is not None and cfg.intensity_aug:
        x = randomise_intensity(x, rng)
    return x[None, None], ref, labels


def randomise_intensity(x: torch.Tensor, rng: np.random.Generator) -> torch.Tensor:
    """Contrast, brightness, gamma, Gaussian noise, blur and a smooth bias field, in [0, 1]."""
    arr = x.numpy().astype(np.float32)
    mean = arr.mean()
    arr = (arr - mean) * rng.uniform(0.75, 1.25) + mean + rng.uniform(-0.05, 0.05)
    arr = np.clip(arr, 0.0, 1.0) ** rng.uniform(0.8, 1.25)
    if rng.random() < 0.3:
        arr = gaussian_filter(arr, rng.uniform(0.3, 1.0))
    if rng.random() < 0.3:
        coarse = rng.normal(0.0, 1.0, (4, 4, 4))
        bias = torch.nn.functional.interpolate(torch.as_tensor(coarse, dtype=torch.float32)[None, None], size=arr.shape, mode="trilinear", align_corners=True)[0, 0].numpy()
        arr = arr * (1.0 + 0.1 * bias / max(np.abs(bias).max(), 1e-6))
    arr = arr + rng.normal(0.0, rng.uniform(0.0, 0.03), arr.shape).astype(np.float32)
    return torch.as_tensor(np.clip(arr, 0.0, 1.0))
