"""Training configuration of the snap network (typed; saved with every run)."""

from __future__ import annotations

from typing import Literal

from pydantic import Field

from ..config import StageConfig


class TrainConfig(StageConfig):
    """Snap training: data, network, losses (method.md §6, §11) and schedule."""

    mode: Literal["vol", "smooth", "surface"] = Field("vol", description="regulariser: strain (vol), bending (smooth), surface terms")
    input_size: int = Field(128, ge=32, le=256, description="network input voxels per axis (the crop is always 160 mm)")
    crop_mm: float = Field(160.0, gt=0, description="edge of the cubic crop (mm)")
    control_spacing: int = Field(3, ge=2, le=8, description="control-point spacing in voxels of the 128³ crop")
    base_width: int = Field(16, ge=4, le=64)
    levels: int = Field(5, ge=3, le=6)
    dropout: float = Field(0.1, ge=0.0, lt=1.0)
    deep_supervision: int = Field(2, ge=0, le=4, description="extra heads on coarser decoder levels")
    affine: bool = Field(False, description="global affine head applied after the flow: x -> A (phi(x) - c) + c + t (true in the shipped configs)")
    lambda_strain: float = Field(1.0, ge=0.0, description="lambda_0: weight of the strain energy (vol)")
    lambda_thickness: float = Field(10.0, ge=0.0, description="lambda_1: anisotropy inside the strain energy")
    lambda_bending: float = Field(1.0, ge=0.0, description="weight of the bending energy (smooth)")
    lambda_normal: float = Field(10.0, ge=0.0, description="lambda_3 (surface)")
    lambda_laplacian: float = Field(1.0, ge=0.0, description="lambda_4 (surface)")
    lambda_edge: float = Field(0.01, ge=0.0, description="lambda_5 (surface)")
    lr: float = Field(1e-4, gt=0.0, description="initial Adam learning rate")
    lr_schedule: Literal["constant", "poly"] = Field("poly", description="poly: lr (1 - step/total)^0.9 (nnU-Net)")
    init: str | None = Field(None, description="checkpoint whose model weights start the run (fine-tuning, e.g. surface from vol; a smaller base_width that divides this one is widened)")
    epochs: int = Field(8000, ge=1)
    steps_per_epoch: int = Field(0, ge=0, description="0: one step per training case")
    jitter_mm: float = Field(5.0, ge=0.0, description="std of the Gaussian crop-centre jitter")
    rotation_deg: float = Field(10.0, ge=0.0, description="augmentation: rotations up to ± this about each axis")
    scale: float = Field(0.1, ge=0.0, lt=0.5, description="augmentation: isotropic scaling up to ± this")
    intensity_aug: bool = True
    deform_probability: float = Field(0.9, ge=0.0, le=1.0, description="probability of the random diffeomorphic warp")
    deform_mm: float = Field(5.0, ge=0.0, le=15.0, description="largest displacement of that warp (mm)")
    val_fraction: float = Field(0.2, ge=0.0, lt=1.0)
    seed: int = 0
    checkpoint_every: int = Field(50, ge=1, description="steps between checkpoints")
    template_resolution: Literal["coarse", "standard", "fine"] = "standard"
