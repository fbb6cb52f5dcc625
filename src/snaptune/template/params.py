"""Anatomical parameters of the aortic-root template (all lengths in mm, angles in degrees).

Template frame: the aortic axis is +z, the nadirs of the leaflet attachment lines lie in
the plane z = 0 (the annulus), the ascending aorta goes towards +z, the LV towards -z.
Defaults describe an average adult root; the allowed ranges are adult anatomy and are
enforced: a value outside them is rejected with a message naming the parameter.
"""

from __future__ import annotations

from typing import Literal

import numpy as np

from pydantic import Field, model_validator

from ..config import ConfigError, StageConfig


def _mm(default: float, lo: float, hi: float, doc: str):
    return Field(default, ge=lo, le=hi, description=doc, json_schema_extra={"unit": "mm"})


class Resolution(StageConfig):
    """Cell counts. ``standard`` meets the quality targets; ``fine`` doubles the leaflets."""

    leaflet_arc_cells: int = Field(12, ge=4, le=64, description="cells along a leaflet's attachment line")
    leaflet_radial_cells: int = Field(10, ge=4, le=64, description="cells from attachment to free edge")
    leaflet_layers: int = Field(1, ge=1, le=4, description="hex layers through a leaflet")
    wall_layers: int = Field(2, ge=2, le=6, description="hex layers through the aortic wall")
    lv_extra_layers: int = Field(3, ge=1, le=8, description="LV layers outside the wall's layers")
    rows_below_crown: int = Field(4, ge=2, le=32, description="wall rows between root base and attachment line")
    rows_above_crown: int = Field(6, ge=2, le=32, description="wall rows between attachment line and STJ")
    rows_ascending: int = Field(14, ge=4, le=64, description="wall rows of the ascending aorta")
    rows_lv: int = Field(10, ge=3, le=64, description="rows of the LV outflow part")


RESOLUTIONS = {
    "coarse": Resolution(
        leaflet_arc_cells=6, leaflet_radial_cells=6, rows_below_crown=3, rows_above_crown=4, rows_ascending=8, rows_lv=6
    ),
    "standard": Resolution(),
    "fine": Resolution(
        leaflet_arc_cells=20,
        leaflet_radial_cells=16,
        leaflet_layers=2,
        wall_layers=3,
        lv_extra_layers=4,
        rows_below_crown=6,
        rows_above_crown=10,
        rows_ascending=24,
        rows_lv=16,
    ),
}


class TemplateParams(StageConfig):
    """Parameters of the parametric aortic-root template."""

    variant: Literal["tricuspid", "bicuspid"] = "tricuspid"
    resolution: Literal["coarse", "standard", "fine"] = "standard"

    annulus_diameter: float = _mm(23.0, 18.0, 32.0, "lumen diameter at the annulus (virtual basal ring)")
    sinus_depth: float = _mm(3.5, 0.5, 8.0, "radial bulge of each sinus beyond the annulus-STJ profile")
    sinus_height: float = _mm(19.0, 12.0, 30.0, "height of the sinotubular junction above the nadirs")
    stj_ratio: float = Field(0.95, ge=0.75, le=1.35, description="STJ diameter / annulus diameter")
    ascending_ratio: float = Field(1.05, ge=0.8, le=1.6, description="distal ascending diameter / STJ diameter")
    ascending_length: float = _mm(30.0, 25.0, 80.0, "length of ascending aorta above the STJ")
    root_base_height: float = _mm(2.5, 1.0, 8.0, "aortic wall below the nadirs, down to the LV junction")
    wall_thickness: float = _mm(2.0, 1.0, 4.0, "aortic wall thickness")

    commissure_height: float = _mm(15.0, 8.0, 25.0, "height of the commissures above the nadirs")
    coaptation_height: float = _mm(10.0, 4.0, 22.0, "height of the leaflets' central coaptation point")
    leaflet_thickness: float = _mm(1.0, 0.4, 1.6, "leaflet thickness")
    leaflet_billow: float = Field(
        2.2,
        ge=2.0,
        le=4.0,
        description="belly of the closed leaflet: its height runs from the coaptation point (rho = 0) to the "
        "attachment line (rho = 1) as 1 - (1 - rho^2)^b; larger b = deeper belly",
    )
    coaptation_gap: float = _mm(0.4, 0.1, 1.5, "gap between neighbouring leaflets' free edges")
    free_edge_inset: float = _mm(1.2, 0.5, 4.0, "radius of the leaflets' inner free edge around the centre")

    lv_diameter: float = _mm(38.0, 24.0, 70.0, "LV cavity diameter at the bottom of the modelled outflow part")
    lv_length: float = _mm(25.0, 12.0, 60.0, "length of the modelled LV outflow part below the root base")
    lv_wall_thickness: float = _mm(10.0, 5.0, 18.0, "LV myocardium thickness")
    lv_tilt: float = Field(15.0, ge=0.0, le=45.0, description="tilt of the LV axis against the aortic axis", json_schema_extra={"unit": "deg"})

    @model_validator(mode="after")
    def _consistent(self) -> "TemplateParams":
        if self.commissure_height + self.leaflet_thickness + 1.0 > self.sinus_height:
            raise ValueError(
                f"commissure_height ({self.commissure_height} mm) + leaflet_thickness + 1 mm must stay below "
                f"sinus_height ({self.sinus_height} mm)"
            )
        if self.coaptation_height >= self.commissure_height:
            raise ValueError(
                f"coaptation_height ({self.coaptation_height} mm) must be below commissure_height "
                f"({self.commissure_height} mm)"
            )
        # the sinus profile R0 + D sin^2(pi z / H) bends with curvature 2 pi^2 D / H^2 at the
        # annulus and the STJ; the wall (offset along the normal) folds if thicker than its radius
        bend_radius = self.sinus_height**2 / (2.0 * np.pi**2 * self.sinus_depth)
        if bend_radius < 1.3 * self.wall_thickness:
            raise ValueError(
                f"sinuses too deep for their height: sinus_height^2 / (2 pi^2 sinus_depth) = {bend_radius:.2f} mm "
                f"must be >= 1.3 * wall_thickness = {1.3 * self.wall_thickness:.2f} mm; lower sinus_depth or "
                f"wall_thickness, or raise sinus_height"
            )
        flare = (self.lv_diameter - self.annulus_diameter) / 2.0
        if flare <= 0:
            raise ValueError(f"lv_diameter ({self.lv_diameter} mm) must exceed annulus_diameter ({self.annulus_diameter} mm)")
        # the LV endocardium flares as r = r_a + flare (d/L)^2: its profile curvature radius
        # L^2 / (2 flare) must exceed the wall thickness, or the myocardium folds over
        if self.lv_length**2 / (2.0 * flare) < 2.2 * self.lv_wall_thickness:
            raise ValueError(
                f"LV too short for its flare and thickness: lv_length^2 / (lv_diameter - annulus_diameter) = "
                f"{self.lv_length**2 / (2 * flare):.1f} mm must be >= 2.2 * lv_wall_thickness = "
                f"{2.2 * self.lv_wall_thickness:.1f} mm; lengthen the LV, narrow it or thin its wall"
            )
        bend = np.deg2rad(self.lv_tilt) * (self.lv_diameter / 2.0 + self.lv_wall_thickness)
        if bend > 0.6 * self.lv_length:
            raise ValueError(
                f"lv_tilt ({self.lv_tilt} deg) bends the LV too sharply for lv_length {self.lv_length} mm and its "
                f"outer radius; reduce lv_tilt or lengthen the LV"
            )
        return self

    @property
    def n_leaflets(self) -> int:
        return 3 if self.variant == "tricuspid" else 2

    def cells(self) -> Resolution:
        """Cell counts for this resolution (bicuspid leaflets get 1.5x the arc cells)."""
        res = RESOLUTIONS[self.resolution].model_copy()
        if self.variant == "bicuspid":
            res.leaflet_arc_cells = round(res.leaflet_arc_cells * 1.5)
        return res


__all__ = ["TemplateParams", "Resolution", "RESOLUTIONS", "ConfigError"]
