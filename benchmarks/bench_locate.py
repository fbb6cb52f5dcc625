"""Benchmark: automatic region of interest on held-out phantoms and on images with no heart.

Usage: python benchmarks/bench_locate.py DATA_DIR [--locator PATH] [--real CT.nii.gz]
Per case: distance (mm) between the found root centre and the labels' bounding-box centre
(the point snap crops are centred on in training), the locator's confidence, the blood HU at
the centre and the time (read + overview + network). Then the same for pure-noise and
water-like images, which must be refused (NoHeartError).
"""

from __future__ import annotations

import argparse
import time

import numpy as np

from snaptune.geometry.grid import ImageGrid
from snaptune.io.dataset import list_cases, read_case
from snaptune.io.image import read_image
from snaptune.locate import NoHeartError, load_locator, locate_root
from snaptune.io.dataset import root_centre


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("data")
    parser.add_argument("--locator", default=None)
    parser.add_argument("--real", default=None, help="a real CTA (no labels): prints what was found")
    args = parser.parse_args()
    net = load_locator(args.locator)
    errors, confs = [], []
    for folder in list_cases(args.data):
        case = read_case(folder)
        t0 = time.perf_counter()
        image, grid = read_image(case.image)
        found = locate_root(image, grid, net, min_confidence=0.0, min_blood_hu=-2000.0)
        seconds = time.perf_counter() - t0
        errors.append(float(np.linalg.norm(found.centre_mm - root_centre(case.labels))))
        confs.append(found.confidence)
        print(f"{folder.name}: error {errors[-1]:.2f} mm, confidence {found.confidence:.3f}, blood {found.blood_hu:.0f} HU, {seconds:.2f} s")
    e = np.array(errors)
    print(f"phantoms: error mean {e.mean():.2f} mm, median {np.median(e):.2f}, max {e.max():.2f}; min confidence {min(confs):.3f} (n={len(e)})")
    rng = np.random.default_rng(0)
    grid = ImageGrid((120, 140, 140), (1.25, 1.25, 1.25))
    for name, img in (
        ("uniform noise -1000..1000 HU", rng.uniform(-1000, 1000, grid.shape)),
        ("water + 20 HU noise", rng.normal(0, 20, grid.shape)),
        ("gaussian noise 0 ± 300 HU", rng.normal(0, 300, grid.shape)),
    ):
        try:
            found = locate_root(img.astype(np.float32), grid, net)
            print(f"{name}: NOT refused, centre {found.as_dict()}")
        except NoHeartError as err:
            print(f"{name}: refused: {err}")
    if args.real:
        image, grid = read_image(args.real)
        t0 = time.perf_counter()
        found = locate_root(image, grid, net)
        print(f"{args.real}: {found.as_dict()} in {time.perf_counter() - t0:.2f} s")


if __name__ == "__main__":
    main()
