"""Figure: `snaptune mesh` (automatic region of interest unless a centre is given) on CT slices.

Usage: python scripts/figure_mesh_on_ct.py OUT.png IMAGE[@X,Y,Z] [IMAGE ...] [--model M] [--locator L]
(``@X,Y,Z``: crop centre in world mm instead of the automatic region of interest.)
For each IMAGE one row: axial, coronal and sagittal slices through the crop centre, the 160 mm
snap crop (cyan square) and the cut of each predicted base surface (one colour per class).
An IMAGE inside a phantom case folder also gets its ground-truth surfaces (white).
"""

from __future__ import annotations

import argparse
import tempfile
from pathlib import Path

import numpy as np

from snaptune.io.image import read_image
from snaptune.io.vtu import read_vtu
from snaptune.pipeline import mesh_ct
from snaptune.report.overlay import overlay_row, write_overlay


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("out")
    parser.add_argument("images", nargs="+")
    parser.add_argument("--model", default=None)
    parser.add_argument("--locator", default=None)
    args = parser.parse_args()
    rows = []
    with tempfile.TemporaryDirectory() as tmp:
        for i, spec in enumerate(args.images):
            path, _, at = spec.partition("@")
            given = [float(v) for v in at.split(",")] if at else None
            summary = mesh_ct(path, Path(tmp) / str(i), model=args.model, locator=args.locator, centre_mm=given)
            centre = np.array(summary["crop_centre_mm"])
            gt = Path(path).parent / "mesh.vtu"
            q = summary["quality"]["all"]
            roi = f"confidence {summary['roi']['confidence']:.2f}" if summary["roi"]["source"] == "locator" else "centre given"
            title = (f"{Path(path).parent.name}/{Path(path).name}: crop at {np.round(centre, 1).tolist()} mm ({roi}), "
                     f"{q['inverted']} inverted, {summary['timings']['total']:.1f} s")
            image, grid = read_image(path)
            rows.append(overlay_row(title, image, grid, read_vtu(Path(tmp) / str(i) / "mesh.vtu"), centre,
                                    read_vtu(gt) if gt.is_file() else None, summary["config"]["crop_mm"]))
    write_overlay(args.out, rows)
    print(f"wrote {args.out}")


if __name__ == "__main__":
    main()
