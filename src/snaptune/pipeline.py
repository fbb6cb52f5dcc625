"""The main job as one function: CT in, simulation-ready mesh and its report out.

``mesh_ct(image, out_dir, ...)`` is what ``snaptune mesh`` calls. It writes

    out_dir/mesh.vtu (+ .vtu.json)   the mesh in world mm (overlays the CT)
    out_dir/mesh.inp                 CalculiX / Abaqus model
    out_dir/surfaces/<class>.vtp     predicted base surfaces, label class names
    out_dir/summary.json             crop centre, ROI, timings per stage, quality per part, versions, config
    out_dir/overlay.png              the base surfaces cut on axial/coronal/sagittal CT slices (QC)

Stages so far: load, locate (automatic region of interest, unless a centre is given),
preprocess (model loading, crop resampling and normalisation), snap (network and
integration of the deformation), export. Later stages (tune, attach) slot in
after snap.
"""

from __future__ import annotations

import json
import time
from pathlib import Path
from typing import Any

import numpy as np

from .config import provenance
from .evaluate import quality_report
from .io.atomic import write_text_atomic
from .io.dataset import write_base_surfaces
from .io.image import read_image
from .io.inp import write_inp
from .io.vtu import write_vtu
from .report.overlay import overlay_row, write_overlay
from .training import resolve_device


class InputError(ValueError):
    """The input image cannot be meshed (and why)."""


def check_ct(image: np.ndarray, spacing) -> None:
    """Reject inputs that are not a usable CT, with the reason and what to do."""
    if image.ndim != 3:
        raise InputError(f"image has {image.ndim} dimensions; a 3-D CT volume is needed")
    if not np.all(np.isfinite(image)):
        raise InputError("image contains NaN or infinite values; fix or re-export the scan")
    lo, hi = float(image.min()), float(image.max())
    if hi - lo < 1.0:
        raise InputError(f"image is constant ({lo:g}); it holds no anatomy")
    extent = np.array(image.shape[::-1]) * np.asarray(spacing)
    if extent.min() < 60.0:
        raise InputError(f"field of view {extent.round(1).tolist()} mm is too small; the aortic root needs >= 60 mm per axis")
    if lo > -200.0 or hi < 150.0:
        raise InputError(
            f"intensities {lo:g}..{hi:g} do not look like a contrast CT in Hounsfield units (air near -1000, "
            "contrast blood above 150); convert the scan to HU"
        )


def mesh_ct(
    image_path: str | Path,
    out_dir: str | Path,
    method: str = "snap",
    model: str | Path | None = None,
    centre_mm=None,
    device: str = "cpu",
    locator: str | Path | None = None,
) -> dict[str, Any]:
    """Mesh the aortic root of one CT; returns the summary written to summary.json.

    ``model`` / ``locator``: snap and locator checkpoints (default: the shipped ones);
    ``centre_mm``: crop centre (world mm, LPS) instead of the automatic region of interest.
    """
    from .locate import load_locator, locate_root
    from .snap.inference import load_model, prepare_input, snap

    if method != "snap":
        raise ValueError(f"unknown method {method!r}; available: snap")
    device = str(resolve_device(device))
    timings: dict[str, float] = {}
    t_all = time.perf_counter()
    t = time.perf_counter()
    image, grid = read_image(image_path)
    timings["load"] = time.perf_counter() - t
    check_ct(image, grid.spacing)
    t = time.perf_counter()
    if centre_mm is None:
        found = locate_root(image, grid, load_locator(locator, device))
        centre, roi = found.centre_mm, {"source": "locator", **found.as_dict()}
        timings["locate"] = time.perf_counter() - t
    else:
        centre = np.asarray(centre_mm, dtype=np.float64)
        roi = {"source": "user", "centre_mm": centre.tolist()}
    t = time.perf_counter()
    net = load_model(model, device)
    x, crop = prepare_input(net, image, grid, centre)
    timings["preprocess"] = time.perf_counter() - t
    t = time.perf_counter()
    mesh = snap(net, x, crop)
    timings["snap"] = time.perf_counter() - t
    t = time.perf_counter()
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    record = provenance(net.cfg, command="mesh", method=method, image=str(image_path), crop_centre_mm=centre.tolist())
    write_vtu(mesh, out_dir / "mesh.vtu", record)
    write_inp(mesh, out_dir / "mesh.inp")
    write_base_surfaces(mesh, out_dir / "surfaces")
    q = quality_report(mesh)
    title = f"{Path(image_path).name}: crop centre {np.round(centre, 1).tolist()} mm ({roi['source']}), {q['all']['inverted']} inverted cells"
    write_overlay(out_dir / "overlay.png", [overlay_row(title, image, grid, mesh, centre, crop_mm=net.cfg.crop_mm)])
    timings["export"] = time.perf_counter() - t
    timings["total"] = time.perf_counter() - t_all
    summary = {
        "crop_centre_mm": centre.tolist(),
        "roi": roi,
        "timings": {k: round(v, 3) for k, v in timings.items()},
        "quality": q,
        **record,
    }
    write_text_atomic(out_dir / "summary.json", json.dumps(summary, indent=2))
    return summary
