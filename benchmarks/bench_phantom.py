"""Benchmark: phantom generation time per standard case, and scaling with --workers.

Usage: python benchmarks/bench_phantom.py [--cases 4]
Each case's own time (case.json "seconds") is printed with its voxel count; then the same
four cases are generated with 1 and with 2 worker processes and the wall times compared.
"""

from __future__ import annotations

import argparse
import json
import statistics
import tempfile
import time
from pathlib import Path

import numpy as np

from snaptune.phantom import PhantomConfig, generate


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--cases", type=int, default=4)
    parser.add_argument("--seed", type=int, default=2024)
    args = parser.parse_args()
    cfg = PhantomConfig()
    walls = {}
    for workers in (1, 2):
        with tempfile.TemporaryDirectory() as tmp:
            t0 = time.perf_counter()
            paths = generate(tmp, args.cases, args.seed, cfg, workers=workers, progress=False)
            walls[workers] = time.perf_counter() - t0
            if workers == 1:
                secs = []
                for p in paths:
                    meta = json.loads((Path(p) / "case.json").read_text())
                    voxels = int(np.prod(meta["image"]["shape_dhw"]))
                    secs.append(meta["seconds"])
                    sp = meta["image"]["spacing_xyz_mm"]
                    print(f"{Path(p).name}: {meta['seconds']:.1f} s, {voxels / 1e6:.1f} M voxels ({sp[0]:.2f} x {sp[1]:.2f} x {sp[2]:.2f} mm)")
                print(f"per standard case: median {statistics.median(secs):.1f} s, max {max(secs):.1f} s")
    print(f"{args.cases} cases: 1 worker {walls[1]:.1f} s, 2 workers {walls[2]:.1f} s, speed-up {walls[1] / walls[2]:.2f}")


if __name__ == "__main__":
    main()
