"""Benchmark: the tune objective (forward + backward) and chamfer, against a naive dense route.

Tune objective: standard template, 128³ crop at 1.25 mm, control spacing 3 voxels (46³
control points); vertices integrated point-wise (RK4, 2 steps) through the B-spline
velocity, symmetric squared chamfer on every base surface against label points, plus the
strain energy Psi on every cell. Naive dense baseline: the same loss with the velocity
upsampled by a 3-D transposed convolution, integrated by 7-step scaling and squaring on the
whole 128³ grid, sampled at the vertices, and brute-force (cdist) chamfer.

Usage: python benchmarks/bench_kernel.py [--iters N]
The last line is: tune-objective: X s/iter, naive dense: Y s/iter, speed-up Z
"""

from __future__ import annotations

import argparse
import json
import platform
import resource
import subprocess
import sys
import time

import numpy as np
import torch
import torch.nn.functional as F

from snaptune.geometry.bspline import bspline_weights
from snaptune.geometry.diffeo import integrate_points, sample, scaling_and_squaring
from snaptune.geometry.distance import chamfer
from snaptune.geometry.grid import ControlGrid, ImageGrid
from snaptune.geometry.strain import StrainEnergy
from snaptune.template import build_template

SHAPE, SPACING = (128, 128, 128), 3


def problem():
    """Template, crop, vertex voxel coordinates, per-class base nodes and label points."""
    mesh = build_template()
    crop = ImageGrid.centred(mesh.points.mean(axis=0), SHAPE, (1.25, 1.25, 1.25))
    verts = crop.world_to_voxel(torch.as_tensor(mesh.points, dtype=torch.float32))
    rng = np.random.default_rng(0)
    classes, labels = [], []
    for comp in mesh.components:
        nodes = np.unique(comp.base_faces)
        classes.append(torch.as_tensor(nodes))
        faces = mesh.points[comp.base_faces]  # label points: face samples of a shifted surface
        w = rng.dirichlet(np.ones(4), size=(len(faces), 4))
        samples = np.einsum("fsk,fkd->fsd", w, faces).reshape(-1, 3) + rng.normal(0, 0.5, 3)
        labels.append(torch.as_tensor(samples, dtype=torch.float32))
    return mesh, crop, verts, classes, labels


def objective(mesh, crop, energy, classes, labels, positions_vox, cdist: bool):
    world = crop.voxel_to_world(positions_vox)
    if cdist:
        cd = [0.5 * (torch.cdist(world[c], y).min(1).values.pow(2).mean() + torch.cdist(y, world[c]).min(1).values.pow(2).mean()) for c, y in zip(classes, labels)]
    else:
        cd = [chamfer(world[c], y) for c, y in zip(classes, labels)]
    return torch.stack(cd).mean() + energy(world)


def transposed_conv_upsample(ctrl: torch.Tensor) -> torch.Tensor:
    """Naive dense B-spline upsampling: conv_transpose3d with the sampled cubic kernel."""
    s = SPACING
    t = torch.arange(s, dtype=ctrl.dtype) / s
    w = bspline_weights(t)  # (s, 4): weight of control k for offset t
    k1 = w.T.flip(0).reshape(-1)  # 1-D kernel of length 4s
    k3 = k1[:, None, None] * k1[None, :, None] * k1[None, None, :]
    weight = torch.zeros(3, 1, 4 * s, 4 * s, 4 * s, dtype=ctrl.dtype)
    weight[:, 0] = k3
    out = F.conv_transpose3d(ctrl, weight, stride=s, groups=3)
    off = 2 * s  # align control index 1 with voxel 0
    return out[:, :, off : off + SHAPE[0], off : off + SHAPE[1], off : off + SHAPE[2]]


def run(part: str, iters: int) -> dict:
    torch.manual_seed(0)
    mesh, crop, verts, classes, labels = problem()
    energy = StrainEnergy(mesh)
    ctrl = (ControlGrid(SHAPE, SPACING).zeros() + 0.05 * torch.randn(1, 3, 46, 46, 46)).requires_grad_(True)
    times = []
    for i in range(iters + 2):
        t0 = time.perf_counter()
        if part == "tune":
            pos = integrate_points(ctrl, SPACING, verts)
        else:
            u = scaling_and_squaring(transposed_conv_upsample(ctrl), steps=7)
            pos = verts + sample(u, verts[None])[0]
        loss = objective(mesh, crop, energy, classes, labels, pos, cdist=part == "naive")
        ctrl.grad = None
        loss.backward()
        if i >= 2:
            times.append(time.perf_counter() - t0)
    return {"seconds": float(np.median(times)), "peak_rss_mb": resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024}


def chamfer_20k(iters: int) -> float:
    g = torch.Generator().manual_seed(0)
    a = torch.randn(20000, 3, generator=g).requires_grad_(True)
    b = torch.randn(20000, 3, generator=g).requires_grad_(True)
    times = []
    for i in range(iters + 2):
        t0 = time.perf_counter()
        chamfer(a, b).backward()
        if i >= 2:
            times.append(time.perf_counter() - t0)
    return float(np.median(times))


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--iters", type=int, default=10)
    parser.add_argument("--part", choices=["tune", "naive"], help=argparse.SUPPRESS)
    args = parser.parse_args()
    if args.part:  # child process: one measurement, own peak memory
        print(json.dumps(run(args.part, args.iters)))
        return
    print(f"machine: {platform.machine()}, {torch.get_num_threads()} torch threads, torch {torch.__version__}")
    res = {}
    for part, iters in (("tune", args.iters), ("naive", max(2, args.iters // 3))):
        out = subprocess.run([sys.executable, __file__, "--part", part, "--iters", str(iters)], capture_output=True, text=True, check=True)
        res[part] = json.loads(out.stdout.strip().splitlines()[-1])
        print(f"{part:6s}: {res[part]['seconds']:.3f} s/iter, peak RSS {res[part]['peak_rss_mb']:.0f} MB")
    print(f"chamfer 20k x 20k forward+backward: {chamfer_20k(args.iters):.4f} s")
    t, n = res["tune"]["seconds"], res["naive"]["seconds"]
    print(f"tune-objective: {t:.3f} s/iter, naive dense: {n:.3f} s/iter, speed-up {n / t:.1f}")


if __name__ == "__main__":
    main()
