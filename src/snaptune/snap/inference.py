"""Snap inference: a CT and a crop centre in, the deformed template (world mm) out.

A model is a checkpoint written by :mod:`snaptune.snap.train` (``best.pt`` / ``last.pt``) or
a folder holding ``model.pt``; it carries its TrainConfig, so inference rebuilds exactly
the network and template it was trained with.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import torch

from ..geometry.grid import ImageGrid
from ..mesh.core import Mesh
from ..models import checkpoint_file, shipped_model
from .config import TrainConfig
from .model import REFERENCE_SIZE, SnapModel
from .preprocess import normalise, resample


class ModelError(ValueError):
    """A model file is missing or is not a snaptune snap checkpoint."""


def load_model(path: str | Path | None = None, device: str = "cpu", mode: str = "vol") -> SnapModel:
    """Load a snap model from a checkpoint file or a model folder, else the shipped ``snap-<mode>``."""
    path = checkpoint_file(shipped_model(f"snap-{mode}") if path is None else path)
    if not path.is_file():
        raise ModelError(f"no snap model at {path}; train one with `snaptune train` or pass --model")
    try:
        state = torch.load(path, map_location="cpu", weights_only=False)
        if state.get("kind", "snap") != "snap":
            raise TypeError(f"a {state['kind']} checkpoint")
        model = SnapModel(TrainConfig(**state["config"]))
        model.load_state_dict(state["model"])
    except (KeyError, RuntimeError, TypeError) as err:
        raise ModelError(f"{path} is not a snaptune snap checkpoint ({err})") from None
    return model.to_device(device).eval()


def prepare_input(model: SnapModel, image: np.ndarray, grid: ImageGrid, centre_mm) -> tuple[torch.Tensor, ImageGrid]:
    """(network input (1, 1, n, n, n) on the model's device, 128³ reference crop) for a crop at ``centre_mm``."""
    cfg = model.cfg
    size = cfg.input_size
    crop_in = ImageGrid.centred(centre_mm, (size,) * 3, (cfg.crop_mm / size,) * 3)
    ref = ImageGrid.centred(centre_mm, (REFERENCE_SIZE,) * 3, (cfg.crop_mm / REFERENCE_SIZE,) * 3)
    return normalise(resample(image, grid, crop_in))[None, None].to(model.device), ref


def snap(model: SnapModel, x: torch.Tensor, ref: ImageGrid) -> Mesh:
    """The deformed template (world mm) for a prepared input (:func:`prepare_input`)."""
    with torch.no_grad():
        vertices = model(x, ref)[0][0]
    return model.template.copy(points=vertices.double().cpu().numpy())


def predict(model: SnapModel, image: np.ndarray, grid: ImageGrid, centre_mm) -> tuple[Mesh, ImageGrid]:
    """Deformed template (world mm) for a HU image on ``grid``, crop centred at ``centre_mm``."""
    x, ref = prepare_input(model, image, grid, centre_mm)
    return snap(model, x, ref), ref
