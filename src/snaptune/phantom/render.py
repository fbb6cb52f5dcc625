r"""Render a phantom CTA: labels at voxel centres, partial volume near surfaces, PSF, noise.

1. every voxel centre is labelled (body frame, then the heart in the template frame through
   phi^-1 and the pose) — exactly where labels may change, by lattice inheritance elsewhere;
2. voxels whose 6-neighbourhood holds another label form the partial-volume band; each band
   voxel is re-sampled at s x s x s sub-voxel points (s = ``supersample`` >= 2) and gets the
   mean intensity of its sub-samples (and its calcium fraction);
3. the intensity image is blurred by a Gaussian PSF (sigma in mm, per axis in voxels), then
   correlated Gaussian noise of the drawn sigma is added; HU are rounded to int16.
"""

from __future__ import annotations

import numpy as np
import torch
from scipy.ndimage import binary_dilation, gaussian_filter

from ..geometry.grid import ImageGrid
from .anatomy import Anatomy
from .scene import CALCIUM, HEART_RADIUS, HeartScene, LABEL_NAMES, body_labels

CHUNK = 1_000_000
COARSE_MM = 2.0  # lattice spacing of the first labelling pass


def draw_intensities(rng: np.random.Generator) -> dict[str, float]:
    """HU per label for one case (contrast-enhanced arterial phase)."""
    bone = float(rng.uniform(300.0, 1000.0))
    return {
        "background": -1000.0,
        "fat": float(rng.uniform(-120.0, -80.0)),
        "lung": float(rng.uniform(-880.0, -820.0)),
        "bone": bone,
        "marrow": float(rng.uniform(150.0, 300.0)),
        "disc": float(rng.uniform(60.0, 110.0)),
        "blood": float(rng.uniform(250.0, 500.0)),
        "right_blood": float(rng.uniform(250.0, 500.0)),
        "wall": float(rng.uniform(60.0, 150.0)),
        "myocardium": float(rng.uniform(80.0, 150.0)),
        "leaflet": float(rng.uniform(60.0, 150.0)),
        "calcium": float(rng.uniform(600.0, 1600.0)),
    }


def label_points(world: np.ndarray, anatomy: Anatomy, scene: HeartScene, root_centre: np.ndarray) -> np.ndarray:
    """Labels of world points (N, 3) mm: body frame everywhere, the heart where it can be."""
    lab = body_labels((world - root_centre).astype(np.float32))
    near = np.flatnonzero(((world - root_centre) ** 2).sum(-1) < HEART_RADIUS**2)
    if len(near):
        q = anatomy.to_template(torch.as_tensor(world[near], dtype=torch.float32)).numpy()
        heart = scene.labels(q)
        lab[near] = np.where(heart > 0, heart, lab[near])
    return lab


def _label_grid(grid: ImageGrid, anatomy: Anatomy, scene: HeartScene, root_centre: np.ndarray, forced) -> np.ndarray:
    """Labels at every voxel centre, evaluated exactly only where they may vary.

    A lattice every ~2 mm (a subset of the voxel centres) is labelled first; a voxel inherits
    the label of its lattice cell when the cell's eight corners (and those of its neighbour
    cells) agree, and is evaluated itself otherwise or when it lies in a ``forced`` region
    (structures thin enough to hide between lattice points: leaflets, calcium).
    """
    shape = np.array(grid.shape)
    stride = np.maximum(1, np.floor(COARSE_MM / np.array(grid.spacing[::-1]))).astype(int)
    axes = [np.unique(np.r_[np.arange(0, n, f), n - 1]) for n, f in zip(shape, stride)]
    kk, jj, ii = np.meshgrid(*axes, indexing="ij")
    flat = np.ravel_multi_index((kk.ravel(), jj.ravel(), ii.ravel()), tuple(shape))
    coarse = _labels_at(grid, flat, anatomy, scene, root_centre).reshape(kk.shape)
    same = np.ones(np.array(coarse.shape) - 1, dtype=bool)
    for dk in (0, 1):
        for dj in (0, 1):
            for di in (0, 1):
                same &= coarse[dk : coarse.shape[0] - 1 + dk, dj : coarse.shape[1] - 1 + dj, di : coarse.shape[2] - 1 + di] == coarse[:-1, :-1, :-1]
    mixed = binary_dilation(~same, iterations=1)
    # every voxel's lattice cell
    cell = [np.clip(np.searchsorted(ax, np.arange(n), side="right") - 1, 0, len(ax) - 2) for ax, n in zip(axes, shape)]
    labels = coarse[:-1, :-1, :-1][np.ix_(*cell)].copy()
    todo = mixed[np.ix_(*cell)]
    todo |= forced
    idx = np.flatnonzero(todo)
    labels.reshape(-1)[idx] = _labels_at(grid, idx, anatomy, scene, root_centre)
    return labels


def _labels_at(grid, flat, anatomy, scene, root_centre) -> np.ndarray:
    out = np.empty(len(flat), dtype=np.uint8)
    for start in range(0, len(flat), CHUNK):
        part = flat[start : start + CHUNK]
        out[start : start + CHUNK] = label_points(_voxel_world(grid, part), anatomy, scene, root_centre)
    return out


def _forced_regions(grid: ImageGrid, anatomy: Anatomy, scene: HeartScene) -> np.ndarray:
    """Voxels near the valve and the calcium nodules (world mm spheres)."""
    p = anatomy.params
    spheres = [(np.array([0.0, 0.0, p.commissure_height / 2.0]), scene.shape.r_annulus + p.sinus_depth + 0.6 * p.commissure_height + 3.0)]
    spheres += [(n.centre, n.radius + 2.0) for n in scene.nodules]
    centres = anatomy.deformation.forward(np.array([c for c, _ in spheres])) @ anatomy.rotation.T + anatomy.translation
    mask = np.zeros(grid.shape, dtype=bool)
    for centre, (_, radius) in zip(centres, spheres):
        vox = grid.world_to_voxel(torch.as_tensor(centre)).numpy()[::-1]  # (k, j, i)
        half = radius / np.array(grid.spacing[::-1]) + 1
        lo = np.maximum(np.floor(vox - half).astype(int), 0)
        hi = np.minimum(np.ceil(vox + half).astype(int) + 1, grid.shape)
        if np.any(hi <= lo):
            continue
        mask[lo[0] : hi[0], lo[1] : hi[1], lo[2] : hi[2]] = True
    return mask


def _voxel_world(grid: ImageGrid, flat_index: np.ndarray, offset=(0.0, 0.0, 0.0)) -> np.ndarray:
    d, h, w = grid.shape
    k, rem = np.divmod(flat_index, h * w)
    j, i = np.divmod(rem, w)
    vox = np.stack([i, j, k], axis=-1).astype(np.float64) + np.asarray(offset)
    m = np.asarray(grid.direction) * np.asarray(grid.spacing)[None, :]
    return vox @ m.T + np.asarray(grid.origin)


def render(
    grid: ImageGrid,
    anatomy: Anatomy,
    scene: HeartScene,
    root_centre: np.ndarray,
    hu: dict[str, float],
    psf_sigma_mm: float,
    noise_sigma: float,
    supersample: int,
    rng: np.random.Generator,
) -> tuple[np.ndarray, np.ndarray]:
    """(int16 HU image, uint8 calcium mask), both (D, H, W) on ``grid``."""
    labels = _label_grid(grid, anatomy, scene, root_centre, _forced_regions(grid, anatomy, scene))
    table = np.array([hu[name] for name in LABEL_NAMES], dtype=np.float32)
    image = table[labels]
    calcium = (labels == CALCIUM).astype(np.float32)
    # partial-volume band: voxels next to a different label
    edge = np.zeros(grid.shape, dtype=bool)
    for axis in range(3):
        diff = np.diff(labels, axis=axis) != 0
        lo = [slice(None)] * 3
        hi = [slice(None)] * 3
        lo[axis], hi[axis] = slice(0, -1), slice(1, None)
        edge[tuple(lo)] |= diff
        edge[tuple(hi)] |= diff
    band = np.flatnonzero(edge)
    s = supersample
    offsets = (np.arange(s) + 0.5) / s - 0.5
    sub = np.stack(np.meshgrid(offsets, offsets, offsets, indexing="ij"), -1).reshape(-1, 3)
    acc = np.zeros(len(band), dtype=np.float32)
    cal = np.zeros(len(band), dtype=np.float32)
    step = max(1, CHUNK // len(sub))
    for start in range(0, len(band), step):
        idx = band[start : start + step]
        pts = np.concatenate([_voxel_world(grid, idx, o) for o in sub])
        lab = label_points(pts, anatomy, scene, root_centre).reshape(len(sub), -1)
        acc[start : start + step] = table[lab].mean(axis=0)
        cal[start : start + step] = (lab == CALCIUM).mean(axis=0)
    image.reshape(-1)[band] = acc
    calcium.reshape(-1)[band] = cal
    sigma_vox = [psf_sigma_mm / sp for sp in grid.spacing[::-1]]  # array axes (z, y, x)
    image = gaussian_filter(image, sigma_vox, mode="nearest")
    noise = gaussian_filter(rng.standard_normal(grid.shape).astype(np.float32), 0.6)
    image += noise * (noise_sigma / float(noise.std()))
    hu_image = np.clip(np.rint(image), -1024, 3071).astype(np.int16)
    return hu_image, (calcium >= 0.5).astype(np.uint8)
