"""Linear-elastic material defaults per part, in the mm / N / MPa / tonne unit system.

The values are common choices for quasi-static aortic-root models, meant as a starting
point that runs, not as patient-specific properties; override them in the export config.

=============  ========  =====  ==================  =========================================
part           E (MPa)   nu     density (t/mm³)     note
=============  ========  =====  ==================  =========================================
aorta          2.0       0.45   1.10e-9             aortic wall, linearised
leaflet_*      3.0       0.45   1.10e-9             valve leaflet, linearised
lv             0.5       0.45   1.05e-9             passive myocardium, linearised
calcium parts  12.6      0.30   2.00e-9             calcified deposit
=============  ========  =====  ==================  =========================================

Poisson's ratio 0.45 keeps the tissue nearly incompressible without locking linear hexes.
"""

from __future__ import annotations

from pydantic import Field

from .config import StageConfig


class Material(StageConfig):
    """Isotropic linear elasticity."""

    youngs_modulus: float = Field(gt=0, le=1e6, description="Young's modulus (MPa)")
    poissons_ratio: float = Field(ge=0.0, lt=0.5, description="Poisson's ratio")
    density: float = Field(1.1e-9, gt=0, description="density (tonne/mm³)")


DEFAULTS = {
    "aorta": Material(youngs_modulus=2.0, poissons_ratio=0.45, density=1.10e-9),
    "leaflet": Material(youngs_modulus=3.0, poissons_ratio=0.45, density=1.10e-9),
    "lv": Material(youngs_modulus=0.5, poissons_ratio=0.45, density=1.05e-9),
    "calcium": Material(youngs_modulus=12.6, poissons_ratio=0.30, density=2.0e-9),
}


def default_material(name: str, kind: str) -> Material:
    """Default material of a component, chosen by its kind, then its name."""
    if kind == "calcium":
        return DEFAULTS["calcium"]
    if name.startswith("leaflet"):
        return DEFAULTS["leaflet"]
    return DEFAULTS.get(name, DEFAULTS["aorta"])
