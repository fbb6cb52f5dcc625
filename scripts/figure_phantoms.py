"""Figure: mid-slices through the aortic root of a standard and a hard phantom beside the real CTA.

Usage: python scripts/figure_phantoms.py REAL_CTA.nii.gz OUT.png [--seed 0]
The phantoms are generated in a temporary folder; slices pass through the root centre
(phantoms: the sinus centre of the ground truth; real CTA: the centre of its field of view,
which holds the root).
"""

from __future__ import annotations

import argparse
import tempfile

import numpy as np
import torch

from snaptune.io.dataset import read_case
from snaptune.io.image import read_image
from snaptune.phantom import PhantomConfig, generate_case
from snaptune.report.slices import orthogonal_slices, slice_panel


def root_centre(meta) -> np.ndarray:
    r = np.asarray(meta["pose"]["rotation_matrix"])
    t = np.asarray(meta["pose"]["translation_mm"])
    return r @ np.array([0.0, 0.0, meta["template_params"]["sinus_height"] / 2.0]) + t


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("real")
    parser.add_argument("out")
    parser.add_argument("--seed", type=int, default=0)
    args = parser.parse_args()
    rows = []
    with tempfile.TemporaryDirectory() as tmp:
        for difficulty in ("standard", "hard"):
            case = read_case(generate_case(tmp, args.seed, 0 if difficulty == "standard" else 1, PhantomConfig(difficulty=difficulty)))
            image, grid = read_image(case.image)
            sp = case.meta["image"]["spacing_xyz_mm"]
            title = f"{difficulty} phantom ({sp[0]:.2f} x {sp[1]:.2f} x {sp[2]:.2f} mm)"
            rows.append((title, orthogonal_slices(image, grid, root_centre(case.meta))))
    image, grid = read_image(args.real)
    centre = grid.voxel_to_world(torch.as_tensor((grid.voxel_size_xyz() - 1) / 2.0, dtype=torch.float64)).numpy()
    rows.append(("real CTA (1.5 mm)", orthogonal_slices(image, grid, centre)))
    slice_panel(rows, args.out)
    print(f"wrote {args.out}")


if __name__ == "__main__":
    main()
