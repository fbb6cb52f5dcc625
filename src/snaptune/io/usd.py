"""USD stage for graphics physics engines (Omniverse / PhysX), written with ``pxr``.

One ``UsdGeom.Mesh`` prim per part under ``/Root/<part>``: the part's outer surface as
triangles with outward winding, ``subdivisionScheme = none``. The stage declares
``metersPerUnit = 0.001`` (coordinates are millimetres) and ``upAxis = Z``; each prim carries
``snaptune:kind`` (tissue / calcium).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from ..mesh.core import Mesh
from .atomic import atomic_paths
from .inp import set_name
from .surface import part_surface


def write_usd(mesh: Mesh, path: str | Path) -> Path:
    """Write the stage to ``path`` (.usd, .usda or .usdc) atomically."""
    from pxr import Gf, Sdf, Usd, UsdGeom, Vt

    path = Path(path)
    with atomic_paths(path) as (tmp,):
        tmp.unlink()  # CreateNew refuses an existing file
        stage = Usd.Stage.CreateNew(str(tmp))
        UsdGeom.SetStageMetersPerUnit(stage, 0.001)
        UsdGeom.SetStageUpAxis(stage, UsdGeom.Tokens.z)
        root = UsdGeom.Xform.Define(stage, "/Root")
        stage.SetDefaultPrim(root.GetPrim())
        for ci, comp in enumerate(mesh.components):
            pts, tris = part_surface(mesh, ci)
            prim = UsdGeom.Mesh.Define(stage, f"/Root/{set_name(comp.name).lower()}")
            prim.CreatePointsAttr(Vt.Vec3fArray([Gf.Vec3f(*map(float, p)) for p in pts]))
            prim.CreateFaceVertexCountsAttr(Vt.IntArray([3] * len(tris)))
            prim.CreateFaceVertexIndicesAttr(Vt.IntArray(tris.reshape(-1).tolist()))
            prim.CreateSubdivisionSchemeAttr(UsdGeom.Tokens.none)
            prim.CreateOrientationAttr(UsdGeom.Tokens.rightHanded)
            lo, hi = pts.min(axis=0), pts.max(axis=0)
            prim.CreateExtentAttr(Vt.Vec3fArray([Gf.Vec3f(*map(float, lo)), Gf.Vec3f(*map(float, hi))]))
            prim.GetPrim().CreateAttribute("snaptune:kind", Sdf.ValueTypeNames.String).Set(comp.kind)
            prim.GetPrim().CreateAttribute("snaptune:name", Sdf.ValueTypeNames.String).Set(comp.name)
        stage.GetRootLayer().Save()
    return path


def read_usd_parts(path: str | Path) -> dict[str, tuple[np.ndarray, np.ndarray]]:
    """Read back {part name: (points, triangles)} from a stage written by :func:`write_usd`."""
    from pxr import Usd, UsdGeom

    stage = Usd.Stage.Open(str(path))
    if stage is None:
        raise ValueError(f"{path} is not a readable USD stage")
    parts = {}
    for prim in stage.Traverse():
        if prim.IsA(UsdGeom.Mesh):
            m = UsdGeom.Mesh(prim)
            pts = np.array(m.GetPointsAttr().Get(), dtype=np.float64)
            idx = np.array(m.GetFaceVertexIndicesAttr().Get(), dtype=np.int64).reshape(-1, 3)
            parts[prim.GetAttribute("snaptune:name").Get()] = (pts, idx)
    return parts
