"""Quality-control picture: a mesh's base surfaces cut on orthogonal CT slices.

Three slices (axial, coronal, sagittal; :func:`.slices.orthogonal_slices`) through a centre;
on each, the cut of every component's base surface in its own colour, optionally a reference
mesh (ground truth) in white and the square of the snap crop in cyan. ``snaptune mesh``
writes one as ``overlay.png`` so that a user sees at a glance whether the mesh sits on the root.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from ..mesh.topology import triangulate
from .slices import PLANES, orthogonal_slices, section_segments, slice_panel

COLOURS = [(255, 80, 80), (80, 255, 80), (80, 160, 255), (255, 200, 0), (255, 80, 255), (255, 140, 0)]
REFERENCE_COLOUR = (255, 255, 255)
CROP_COLOUR = (0, 220, 220)


def contour_layers(mesh, centre_mm, size_mm: float, pixel_mm: float, colour=None) -> list[list]:
    """Per plane, [(segments, colour)] of each component's base surface."""
    out = []
    for plane in PLANES:
        out.append([
            (section_segments(mesh.points, triangulate(c.base_faces), centre_mm, plane, size_mm, pixel_mm), colour or COLOURS[k % len(COLOURS)])
            for k, c in enumerate(mesh.components)
        ])
    return out


def square(edge_mm: float, size_mm: float, pixel_mm: float):
    """(segments, colour) of a centred square of ``edge_mm`` on a slice of ``size_mm``."""
    mid = (round(size_mm / pixel_mm) - 1) / 2.0
    a, b = mid - edge_mm / 2.0 / pixel_mm, mid + edge_mm / 2.0 / pixel_mm
    return np.array([[[a, a], [b, a]], [[b, a], [b, b]], [[b, b], [a, b]], [[a, b], [a, a]]]), CROP_COLOUR


def overlay_row(title: str, image, grid, mesh, centre_mm, reference=None, crop_mm: float | None = None, size_mm: float = 170.0, pixel_mm: float = 0.5) -> tuple:
    """One (title, slices, overlays) row for :func:`.slices.slice_panel`."""
    layers = contour_layers(mesh, centre_mm, size_mm, pixel_mm)
    if reference is not None:
        layers = [r + m for r, m in zip(contour_layers(reference, centre_mm, size_mm, pixel_mm, REFERENCE_COLOUR), layers)]
    if crop_mm is not None:
        layers = [ly + [square(crop_mm, size_mm, pixel_mm)] for ly in layers]
    return title, orthogonal_slices(image, grid, centre_mm, size_mm, pixel_mm), layers


def write_overlay(path: str | Path, rows: list[tuple]) -> Path:
    """PNG of :func:`overlay_row` rows (atomic)."""
    return slice_panel(rows, path)
