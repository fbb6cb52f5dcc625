"""Smoke test on the real CTA crop that comes with the project (../shared/data/real, not in the repo).

No labels come with it; the reference point is the centre of the aortic valve read off axial
slices by hand (valve ring at z ≈ 660 mm, LPS) and is only used with a generous tolerance.
"""

from pathlib import Path

import numpy as np
import torch
import pytest

from snaptune.io.image import read_image
from snaptune.io.vtu import read_vtu
from snaptune.pipeline import mesh_ct

REAL = Path(__file__).resolve().parents[1] / ".." / "shared" / "data" / "real" / "cta_aortic_root_1p5mm.nii.gz"
VALVE_MM = np.array([0.0, -192.0, 662.0])  # hand-read, world mm (LPS)

pytestmark = pytest.mark.skipif(not REAL.is_file(), reason="the real CTA fixture (../shared/data/real) is not beside this checkout")


def test_real_cta_is_found_and_meshed_without_inverted_cells(tmp_path):
    """`snaptune mesh` as a user runs it: shipped weights, automatic region of interest."""
    image, grid = read_image(REAL)
    assert image.shape == (164, 126, 120) and grid.spacing == pytest.approx((1.5, 1.5, 1.5))
    summary = mesh_ct(REAL, tmp_path)
    assert summary["roi"]["source"] == "locator" and summary["roi"]["confidence"] >= 0.3
    assert np.linalg.norm(np.array(summary["crop_centre_mm"]) - VALVE_MM) < 25.0
    assert summary["quality"]["all"]["inverted"] == 0
    pts = read_vtu(tmp_path / "mesh.vtu").points
    lo = grid.voxel_to_world(torch.zeros(3, dtype=torch.float64)).numpy()
    hi = grid.voxel_to_world(torch.as_tensor(grid.voxel_size_xyz() - 1.0, dtype=torch.float64)).numpy()
    assert np.all(pts.min(0) >= np.minimum(lo, hi) - 1.0) and np.all(pts.max(0) <= np.maximum(lo, hi) + 1.0)
    # the mesh stays on the root: its median point is within 25 mm of the valve centre
    assert np.linalg.norm(np.median(pts, axis=0) - VALVE_MM) < 25.0
    assert (tmp_path / "overlay.png").is_file()
