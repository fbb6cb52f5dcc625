"""Benchmark: template generation, quality report and every export format.

Usage: python benchmarks/bench_template.py [--repeat N] [--ccx]
Prints one line per measurement (median wall time over N runs) and the machine.
"""

from __future__ import annotations

import argparse
import platform
import shutil
import statistics
import tempfile
import time
from pathlib import Path

import torch

from snaptune.evaluate import quality_report
from snaptune.export import export_mesh
from snaptune.template import TemplateParams, build_template


def timed(fn, repeat: int) -> float:
    times = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
    return statistics.median(times)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--repeat", type=int, default=5)
    parser.add_argument("--ccx", action="store_true", help="also time a CalculiX valve-opening run (standard)")
    args = parser.parse_args()
    print(f"machine: {platform.processor() or platform.machine()}, {torch.get_num_threads()} torch threads, python {platform.python_version()}")
    for res in ("coarse", "standard", "fine"):
        params = TemplateParams(resolution=res)
        mesh = build_template(params)
        t = timed(lambda: build_template(params), args.repeat)
        print(f"template {res:8s}: {t * 1e3:8.1f} ms  ({mesh.n_points} nodes, {mesh.n_cells} hexes)")
        t = timed(lambda: quality_report(mesh), args.repeat)
        print(f"quality  {res:8s}: {t * 1e3:8.1f} ms")
    mesh = build_template(TemplateParams())
    with tempfile.TemporaryDirectory() as tmp:
        out = Path(tmp)
        for fmt, target in [("vtu", "m.vtu"), ("inp", "m.inp"), ("stl", "stl"), ("obj", "obj"), ("ply", "ply"), ("usd", "m.usdc")]:
            t = timed(lambda: export_mesh(mesh, fmt, out / target), args.repeat)
            print(f"export   {fmt:8s}: {t * 1e3:8.1f} ms  (standard)")
        if args.ccx and shutil.which("ccx"):
            from snaptune.simulate import run_valve_opening

            t0 = time.perf_counter()
            r = run_valve_opening(mesh, out / "ccx", pressure_mmhg=10.0, nlgeom=True)
            print(f"ccx valve opening (standard, NLGEOM, 10 mmHg): {time.perf_counter() - t0:.1f} s, max |u| {r.max_displacement:.3f} mm")


if __name__ == "__main__":
    main()
