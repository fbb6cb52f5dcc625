"""Phantom generator settings (typed, saved in every case.json)."""

from __future__ import annotations

from typing import Literal

from pydantic import Field, model_validator

from ..config import StageConfig

GENERATOR_VERSION = "1"


class PhantomConfig(StageConfig):
    """How a synthetic CTA case is drawn. Lengths in mm, intensities in HU."""

    difficulty: Literal["easy", "standard", "hard"] = "standard"
    calcium: Literal["none", "mild", "heavy"] = "mild"
    resolution: Literal["coarse", "standard", "fine"] = Field("standard", description="template resolution of the GT mesh")
    inplane_spacing: tuple[float, float] = Field((0.5, 1.0), description="range of the in-plane voxel size (mm)")
    slice_spacing: tuple[float, float] = Field((0.6, 1.5), description="range of the slice spacing (mm)")
    fov: tuple[float, float] = Field((175.0, 200.0), description="range of the field of view per axis (mm)")
    supersample: int = Field(2, ge=2, le=4, description="sub-voxels per axis in the partial-volume band")
    max_rotation_deg: float = Field(25.0, ge=0.0, le=45.0, description="rigid pose: rotation about each axis up to ± this")
    max_offset_mm: float = Field(20.0, ge=0.0, le=40.0, description="root centre offset from the FOV centre up to ± this")

    @model_validator(mode="after")
    def _ranges(self) -> "PhantomConfig":
        for name in ("inplane_spacing", "slice_spacing", "fov"):
            lo, hi = getattr(self, name)
            if not 0 < lo <= hi:
                raise ValueError(f"{name} must be a range (low, high) with 0 < low <= high, got ({lo}, {hi})")
        if self.fov[0] < 170.0:
            raise ValueError(f"fov must be at least 170 mm (a 160 mm crop plus margin), got {self.fov[0]}")
        return self
