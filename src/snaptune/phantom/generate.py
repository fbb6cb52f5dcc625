"""Generate phantom cases in the dataset layout (docs/data-format.md).

Case i of a run with seed S draws everything from ``numpy.random.default_rng([S, i])``, so a
case is the same whatever the number of workers, and the same seed gives byte-identical
files. A case is written to a hidden temporary folder and renamed when complete.
"""

from __future__ import annotations

import json
import os
import shutil
import time
from concurrent.futures import ProcessPoolExecutor
from multiprocessing import get_context
from pathlib import Path
from typing import Any

import numpy as np
import torch
from tqdm import tqdm

from .. import __version__
from ..geometry.grid import ImageGrid
from ..io.dataset import write_base_surfaces
from ..io.image import write_image
from ..io.vtu import write_vtu
from .anatomy import sample_anatomy
from .config import GENERATOR_VERSION, PhantomConfig
from .render import draw_intensities, render
from .scene import HeartScene, sample_nodules


def _draw_grid(rng: np.random.Generator, cfg: PhantomConfig, root_centre: np.ndarray) -> tuple[ImageGrid, np.ndarray]:
    s_xy = float(rng.uniform(*cfg.inplane_spacing))
    s_z = float(rng.uniform(*cfg.slice_spacing))
    fov = rng.uniform(*cfg.fov, size=3)
    spacing = (s_xy, s_xy, s_z)
    shape = tuple(int(round(f / s)) for f, s in zip(fov[::-1], spacing[::-1]))  # (D, H, W)
    flips = np.where(rng.random(3) < 0.5, -1.0, 1.0)  # stored axis orientation varies
    offset = rng.uniform(-cfg.max_offset_mm, cfg.max_offset_mm, 3)
    grid = ImageGrid.centred(root_centre - offset, shape, spacing, np.diag(flips))
    return grid, offset


def generate_case(out_dir: str | Path, seed: int, index: int, cfg: PhantomConfig) -> Path:
    """Draw and write case ``index`` of run ``seed`` to ``out_dir/case_<index>``."""
    t0 = time.perf_counter()
    rng = np.random.default_rng([seed, index])
    root_centre = rng.uniform([-40.0, -40.0, -250.0], [40.0, 40.0, 100.0])  # scanner coordinates
    anatomy = sample_anatomy(rng, cfg.difficulty, cfg.resolution, root_centre, cfg.max_rotation_deg)
    nodules = sample_nodules(rng, cfg.calcium, anatomy.params)
    scene = HeartScene(anatomy.params, nodules)
    grid, offset = _draw_grid(rng, cfg, root_centre)
    hu = draw_intensities(rng)
    psf = float(rng.uniform(0.4, 0.8))
    noise = float(rng.uniform(10.0, 40.0))
    image, calcium = render(grid, anatomy, scene, root_centre, hu, psf, noise, cfg.supersample, rng)
    mesh = anatomy.world_mesh()

    out_dir = Path(out_dir)
    final = out_dir / f"case_{index:04d}"
    tmp = out_dir / f".case_{index:04d}.partial"
    shutil.rmtree(tmp, ignore_errors=True)
    (tmp / "labels").mkdir(parents=True)
    try:
        write_image(image, grid, tmp / "image.nii.gz")
        write_image(calcium, grid, tmp / "calcium.nii.gz")
        write_base_surfaces(mesh, tmp / "labels")
        meta = case_record(seed, index, cfg, anatomy, grid, offset, hu, psf, noise, nodules, calcium)
        meta["seconds"] = round(time.perf_counter() - t0, 2)
        write_vtu(mesh, tmp / "mesh.vtu", {"generator": "snaptune phantom", "case": meta["case"], "seed": seed})
        (tmp / "case.json").write_text(json.dumps(meta, indent=2))
        if final.exists():
            shutil.rmtree(final)
        os.replace(tmp, final)
    finally:
        shutil.rmtree(tmp, ignore_errors=True)
    return final


def case_record(seed, index, cfg, anatomy, grid, offset, hu, psf, noise, nodules, calcium) -> dict[str, Any]:
    """Everything drawn for a case, JSON-ready (mm, degrees, HU)."""
    return {
        "case": f"case_{index:04d}",
        "seed": seed,
        "index": index,
        "generator_version": GENERATOR_VERSION,
        "snaptune_version": __version__,
        "config": json.loads(cfg.model_dump_json()),
        "template_params": json.loads(anatomy.params.model_dump_json()),
        "image": {
            "shape_dhw": list(grid.shape),
            "spacing_xyz_mm": list(grid.spacing),
            "origin_mm": list(grid.origin),
            "direction": [list(r) for r in grid.direction],
            "root_offset_from_fov_centre_mm": offset.tolist(),
        },
        "pose": {
            "rotation_deg_xyz": anatomy.rotation_deg.tolist(),
            "rotation_matrix": anatomy.rotation.tolist(),
            "translation_mm": anatomy.translation.tolist(),
            "frame": "world = R phi(template) + t, LPS",
        },
        "deformation": {"max_displacement_mm": anatomy.deformation.max_displacement_mm()},
        "intensities_hu": hu,
        "psf_sigma_mm": psf,
        "noise_sigma_hu": noise,
        "calcium": {
            "level": cfg.calcium,
            "voxels": int(calcium.sum()),
            "nodules": [{"centre_template_mm": n.centre.tolist(), "radius_mm": n.radius, "site": n.site} for n in nodules],
        },
    }


_THREAD_VARS = ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS", "ITK_GLOBAL_DEFAULT_NUMBER_OF_THREADS")


def _worker(args) -> str:
    torch.set_num_threads(1)
    return str(generate_case(*args))


class _single_thread:
    """torch on one thread: results then do not depend on the number of workers."""

    def __enter__(self):
        self.before = torch.get_num_threads()
        torch.set_num_threads(1)

    def __exit__(self, *exc):
        torch.set_num_threads(self.before)


def generate(out_dir: str | Path, n: int, seed: int, cfg: PhantomConfig, workers: int = 1, progress: bool = True) -> list[Path]:
    """Generate cases 0 … n-1 into ``out_dir`` with ``workers`` processes."""
    if n < 1:
        raise ValueError(f"--n must be at least 1, got {n}")
    if workers < 1:
        raise ValueError(f"--workers must be at least 1, got {workers}")
    if seed < 0:
        raise ValueError(f"--seed must be a non-negative integer, got {seed}")
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    jobs = [(out_dir, seed, i, cfg) for i in range(n)]
    bar = tqdm(total=n, desc="phantoms", unit="case", disable=not progress)
    paths = []
    if workers == 1:
        with _single_thread():
            for job in jobs:
                paths.append(generate_case(*job))
                bar.update()
    else:
        # one thread per worker process (inherited by the spawned interpreters)
        saved = {k: os.environ.get(k) for k in _THREAD_VARS}
        os.environ.update({k: "1" for k in _THREAD_VARS})
        try:
            with ProcessPoolExecutor(max_workers=workers, mp_context=get_context("spawn")) as pool:
                for path in pool.map(_worker, jobs):
                    paths.append(Path(path))
                    bar.update()
        finally:
            for k, v in saved.items():
                if v is None:
                    os.environ.pop(k, None)
                else:
                    os.environ[k] = v
    bar.close()
    return paths
