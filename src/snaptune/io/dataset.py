"""The dataset layout (docs/data-format.md): one folder per case.

    CASE/
      image.nii.gz          CT in HU (any format read_image accepts: .nii/.nii.gz/.nrrd/.mha or a DICOM folder "image/")
      labels/<class>.vtp    base-surface label per class (.vtp, .stl, .ply or .npy point cloud), world mm
      calcium.nii.gz        optional uint8 calcium mask on the image grid
      mesh.vtu              optional ground-truth volumetric mesh (template topology)
      case.json             optional meta data

Only ``image`` and ``labels/`` are required. Classes: aorta, lv, leaflet_1, leaflet_2,
leaflet_3 (leaflet_3 absent for bicuspid valves).
"""

from __future__ import annotations

import json
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from .atomic import atomic_paths

LABEL_SUFFIXES = (".vtp", ".stl", ".ply", ".npy")
IMAGE_NAMES = ("image.nii.gz", "image.nii", "image.nrrd", "image.mha", "image")


class DatasetError(ValueError):
    """A case folder does not follow the dataset layout."""


def write_label_surface(points: np.ndarray, triangles: np.ndarray, path: str | Path) -> Path:
    """Write a triangulated label surface (world mm) as VTK PolyData (.vtp), atomically."""
    import pyvista as pv

    faces = np.hstack([np.full((len(triangles), 1), 3), triangles]).ravel()
    surf = pv.PolyData(np.asarray(points, dtype=np.float64), faces)
    with atomic_paths(path) as (tmp,):
        surf.save(str(tmp), binary=True)
    return Path(path)


def write_base_surfaces(mesh, folder: str | Path) -> list[Path]:
    """Each component's base surface as ``folder/<name>.vtp`` (triangles, only its own points)."""
    from ..mesh.topology import triangulate

    paths = []
    for comp in mesh.components:
        tri = triangulate(comp.base_faces)
        used, inverse = np.unique(tri, return_inverse=True)
        paths.append(write_label_surface(mesh.points[used], inverse.reshape(-1, 3), Path(folder) / f"{comp.name}.vtp"))
    return paths


def read_label_points(path: str | Path) -> np.ndarray:
    """Label points (N, 3) in world mm from .vtp / .stl / .ply (vertices) or .npy (array)."""
    path = Path(path)
    if path.suffix == ".npy":
        pts = np.load(path)
    elif path.suffix in (".vtp", ".stl", ".ply"):
        import pyvista as pv

        try:
            pts = np.asarray(pv.read(str(path)).points)
        except Exception as err:  # VTK readers raise various errors
            raise DatasetError(f"label {path} is not a readable surface ({err})".splitlines()[0]) from None
    else:
        raise DatasetError(f"label {path.name}: use one of {', '.join(LABEL_SUFFIXES)}")
    pts = np.asarray(pts, dtype=np.float64)
    if pts.ndim != 2 or pts.shape[1] != 3 or len(pts) == 0 or not np.all(np.isfinite(pts)):
        raise DatasetError(f"label {path} must hold a non-empty (N, 3) array of finite points in mm")
    return pts


@dataclass
class Case:
    """Paths and contents of one case folder (images are read on demand)."""

    root: Path
    image: Path
    labels: dict[str, np.ndarray]
    calcium: Path | None = None
    mesh: Path | None = None
    meta: dict[str, Any] = field(default_factory=dict)


def read_case(root: str | Path) -> Case:
    """Read a case folder; raises :class:`DatasetError` naming what is missing."""
    root = Path(root)
    if not root.is_dir():
        raise DatasetError(f"case folder {root} does not exist")
    image = next((root / n for n in IMAGE_NAMES if (root / n).exists()), None)
    if image is None:
        raise DatasetError(f"{root} has no image (expected one of {', '.join(IMAGE_NAMES)})")
    label_dir = root / "labels"
    files = sorted(p for p in label_dir.glob("*") if p.suffix in LABEL_SUFFIXES) if label_dir.is_dir() else []
    if not files:
        raise DatasetError(f"{root} has no labels/ folder with {', '.join(LABEL_SUFFIXES)} files")
    labels = {p.stem: read_label_points(p) for p in files}
    calcium = next((root / n for n in ("calcium.nii.gz", "calcium.nii", "calcium.nrrd", "calcium.mha") if (root / n).exists()), None)
    meta = json.loads((root / "case.json").read_text()) if (root / "case.json").is_file() else {}
    mesh = root / "mesh.vtu" if (root / "mesh.vtu").is_file() else None
    return Case(root, image, labels, calcium, mesh, meta)


def list_cases(root: str | Path) -> list[Path]:
    """Case folders below a dataset root (folders holding a labels/ folder), sorted."""
    root = Path(root)
    if not root.is_dir():
        raise DatasetError(f"dataset folder {root} does not exist")
    return sorted(p for p in root.iterdir() if p.is_dir() and (p / "labels").is_dir() and not p.name.startswith("."))


def root_centre(labels: dict[str, np.ndarray]) -> np.ndarray:
    """Centre of the bounding box of all label points (world mm): where snap crops are centred
    in training and what the locator learns to find."""
    pts = np.concatenate([np.asarray(v) for v in labels.values()])
    return (pts.min(axis=0) + pts.max(axis=0)) / 2.0
