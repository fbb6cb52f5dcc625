"""Export stage: write a mesh in the formats solvers and viewers read.

``inp``  Abaqus / CalculiX model (one element set, material and section per part, node sets,
         element surfaces); ``vtu``  lossless core format (ParaView / 3D Slicer);
``stl`` / ``obj`` / ``ply``  outer surface of each part, one file per part in a folder;
``usd``  one mesh prim per part, millimetre stage units.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any, Literal

from pydantic import Field

from ..config import StageConfig
from ..io import SURFACE_FORMATS, write_inp, write_part_surfaces, write_usd, write_vtu
from ..mesh.core import Mesh
from ..materials import DEFAULTS, Material, default_material

FORMATS = ("inp", "vtu", "stl", "obj", "ply", "usd")


class ExportConfig(StageConfig):
    """Solver-facing export options."""

    hex_element: Literal["C3D8", "C3D8I", "C3D8R"] = Field(
        "C3D8", description="Abaqus hex element: full (C3D8), incompatible modes (C3D8I, bends well), reduced (C3D8R)"
    )
    materials: dict[str, Material] = Field(default_factory=dict, description="per-part overrides of the default materials")


def export_mesh(
    mesh: Mesh, fmt: str, out: str | Path, config: ExportConfig | None = None, provenance: dict[str, Any] | None = None
) -> list[Path]:
    """Write ``mesh`` as ``fmt`` to ``out`` (a folder for stl/obj/ply); returns the files written."""
    config = config or ExportConfig()
    out = Path(out)
    if fmt not in FORMATS:
        raise ValueError(f"unknown export format {fmt!r}; choose one of {', '.join(FORMATS)}")
    if fmt == "inp":
        return [write_inp(mesh, out, config.materials, config.hex_element)]
    if fmt == "vtu":
        return [write_vtu(mesh, out, provenance)]
    if fmt == "usd":
        if out.suffix not in (".usd", ".usda", ".usdc"):
            raise ValueError(f"USD output must end in .usd, .usda or .usdc, got {out.name!r}")
        return [write_usd(mesh, out)]
    if out.suffix:
        raise ValueError(f"{fmt} export writes one file per part: give a folder for --out, not {out.name!r}")
    return write_part_surfaces(mesh, out, fmt)


__all__ = ["DEFAULTS", "ExportConfig", "FORMATS", "Material", "SURFACE_FORMATS", "default_material", "export_mesh"]
