"""CT images: NIfTI, NRRD, MHA and DICOM series in, NIfTI out (SimpleITK).

Arrays are (D, H, W) = (z, y, x) index order; the geometry is an
:class:`~snaptune.geometry.grid.ImageGrid` in world mm, LPS, exactly as ITK defines it
(world = origin + direction · (spacing ⊙ (x, y, z) index)). NIfTI files are stored by ITK
with their RAS-convention sform/qform; reading them back gives LPS again.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import SimpleITK as sitk

from ..geometry.grid import ImageGrid
from .atomic import atomic_paths


class ImageReadError(ValueError):
    """A file or folder is missing or is not a readable 3-D image."""


def _to_grid(img: sitk.Image) -> ImageGrid:
    d = np.asarray(img.GetDirection(), dtype=np.float64).reshape(3, 3)
    return ImageGrid(tuple(int(s) for s in img.GetSize()[::-1]), tuple(img.GetSpacing()), tuple(img.GetOrigin()), tuple(map(tuple, d)))


def read_image(path: str | Path) -> tuple[np.ndarray, ImageGrid]:
    """Read a 3-D image file or a DICOM series folder: (array (D, H, W), grid)."""
    path = Path(path)
    if not path.exists():
        raise ImageReadError(f"image {path} does not exist")
    try:
        if path.is_dir():
            reader = sitk.ImageSeriesReader()
            files = reader.GetGDCMSeriesFileNames(str(path))
            if not files:
                raise ImageReadError(f"folder {path} holds no DICOM series")
            reader.SetFileNames(files)
            img = reader.Execute()
        else:
            img = sitk.ReadImage(str(path))
    except RuntimeError as err:
        raise ImageReadError(f"{path} is not a readable image ({str(err).strip().splitlines()[-1][:160]})") from None
    if img.GetDimension() != 3 or img.GetNumberOfComponentsPerPixel() != 1:
        raise ImageReadError(f"{path} is a {img.GetDimension()}-D image with {img.GetNumberOfComponentsPerPixel()} channel(s); a 3-D scalar CT is needed")
    return sitk.GetArrayFromImage(img), _to_grid(img)


def write_image(array: np.ndarray, grid: ImageGrid, path: str | Path, compress: bool = True) -> Path:
    """Write a (D, H, W) array with its geometry to ``path`` (.nii.gz, .nrrd, .mha) atomically."""
    if tuple(array.shape) != tuple(grid.shape):
        raise ValueError(f"array shape {array.shape} does not match the grid {grid.shape}")
    img = sitk.GetImageFromArray(np.ascontiguousarray(array))
    img.SetSpacing(tuple(float(s) for s in grid.spacing))
    img.SetOrigin(tuple(float(o) for o in grid.origin))
    img.SetDirection(tuple(float(v) for v in np.asarray(grid.direction).reshape(-1)))
    with atomic_paths(path) as (tmp,):
        sitk.WriteImage(img, str(tmp), useCompression=compress)
    return Path(path)
