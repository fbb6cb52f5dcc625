"""Typed configuration of the locator network and its training (saved with every run)."""

from __future__ import annotations

from typing import Literal

from pydantic import Field

from ..config import StageConfig


class LocatorConfig(StageConfig):
    """Root-centre heat-map network on the 4 mm overview (see :mod:`snaptune.locate`)."""

    spacing_mm: float = Field(4.0, ge=2.0, le=8.0, description="overview voxel size (mm)")
    base_width: int = Field(8, ge=4, le=64)
    levels: int = Field(4, ge=3, le=5, description="resolution levels (down-samplings + 1)")
    sigma_mm: float = Field(8.0, gt=0.0, description="std of the Gaussian target heat map (mm)")
    patch: int = Field(64, ge=32, le=128, description="training patch edge (overview voxels)")
    shift_mm: float = Field(50.0, ge=0.0, description="root placed up to ± this from the patch centre (mm)")
    min_fov_mm: float = Field(100.0, ge=40.0, description="smallest random field of view kept around the root (mm)")
    rotation_deg: float = Field(35.0, ge=0.0, le=60.0, description="random rotation about each axis up to ± this")
    scale: float = Field(0.2, ge=0.0, lt=0.5, description="random anisotropic scaling: each axis by 1 ± up to this")
    hu_jitter: float = Field(80.0, ge=0.0, description="random monotone HU remap: knots moved up to ± this (HU)")
    distractors: int = Field(3, ge=0, le=10, description="up to this many random blobs (any HU) away from the root")
    batch: int = Field(4, ge=1, le=64)
    lr: float = Field(2e-3, gt=0.0)
    lr_schedule: Literal["constant", "poly"] = "poly"
    steps: int = Field(3000, ge=1)
    val_every: int = Field(250, ge=1, description="steps between validations (mean error, mm)")
    val_fraction: float = Field(0.2, ge=0.0, lt=1.0)
    seed: int = 0
    checkpoint_every: int = Field(100, ge=1)
