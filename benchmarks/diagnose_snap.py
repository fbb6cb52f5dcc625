"""Diagnosis: where a snap model's error lies — per class, and how much of it is global.

Usage: python benchmarks/diagnose_snap.py MODEL DATA_DIR [--limit N] [--steps S]
For each case (crop at the labels' bounding-box centre) the snapped mesh's CD per class, then
the CD after re-fitting to the labels, on top of the prediction, (a) the best translation and
(b) the best affine map x -> A (x - c) + c + t about the mesh centroid c (Adam, S steps on the
multi-class squared chamfer of the base surfaces, as in training). A large drop from (b) means
the network misses global position / size / tilt rather than local shape; the fitted diagonal
of A - I (mean over cases) shows a systematic size bias per crop axis.
"""

from __future__ import annotations

import argparse

import numpy as np
import torch

from bench_snap import base_points, model_from_arg
from snaptune.evaluate import surface_distances
from snaptune.geometry.affine import affine_from_params, apply_affine
from snaptune.geometry.distance import multiclass_chamfer
from snaptune.io.dataset import list_cases, read_case, root_centre
from snaptune.io.image import read_image
from snaptune.snap.inference import predict


def refit(points: dict[str, np.ndarray], labels: dict[str, np.ndarray], linear: bool, steps: int) -> tuple[dict[str, np.ndarray], np.ndarray]:
    """(points moved by the best translation or affine map, fitted diag(A) - 1)."""
    names = [n for n in points if n in labels]
    pred = [torch.as_tensor(points[n], dtype=torch.float64) for n in names]
    target = [torch.as_tensor(np.asarray(labels[n]), dtype=torch.float64) for n in names]
    centre = torch.cat(pred).mean(0)
    params = torch.zeros(12, dtype=torch.float64, requires_grad=True)
    opt = torch.optim.Adam([params], lr=0.02)
    mask = torch.ones(12, dtype=torch.float64) if linear else torch.cat([torch.zeros(9), torch.ones(3)]).double()

    def moved():
        matrix, shift = affine_from_params(params * mask, 1.0, 1.0)
        return [apply_affine(p, matrix, shift, centre) for p in pred]

    for _ in range(steps):
        loss = multiclass_chamfer(moved(), target)
        opt.zero_grad()
        loss.backward()
        opt.step()
    with torch.no_grad():
        out = {n: p.numpy() for n, p in zip(names, moved())}
        return out, (params * mask)[[0, 4, 8]].numpy()


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("model")
    parser.add_argument("data")
    parser.add_argument("--limit", type=int, default=8)
    parser.add_argument("--steps", type=int, default=150)
    args = parser.parse_args()
    model = model_from_arg(args.model)
    per_class, rows, diag = {}, [], []
    for folder in list_cases(args.data)[: args.limit or None]:
        case = read_case(folder)
        image, grid = read_image(case.image)
        mesh, _ = predict(model, image, grid, root_centre(case.labels))
        points = base_points(mesh)
        d = surface_distances(points, case.labels)
        for name, v in d.items():
            per_class.setdefault(name, []).append(v["cd"])
        shifted, _ = refit(points, case.labels, linear=False, steps=args.steps)
        fitted, a = refit(points, case.labels, linear=True, steps=args.steps)
        rows.append([d["mean"]["cd"], surface_distances(shifted, case.labels)["mean"]["cd"], surface_distances(fitted, case.labels)["mean"]["cd"]])
        diag.append(a)
        print(f"{folder.name}: CD {rows[-1][0]:.3f} mm, after translation {rows[-1][1]:.3f}, after affine {rows[-1][2]:.3f}; diag(A) - 1 = {np.round(a, 3)}")
    print("per class CD mm: " + ", ".join(f"{n} {np.mean(v):.3f}" for n, v in per_class.items()))
    r = np.array(rows)
    print(f"mean CD {r[:, 0].mean():.3f} mm, after the best translation {r[:, 1].mean():.3f}, after the best affine {r[:, 2].mean():.3f}; mean diag(A) - 1 = {np.round(np.mean(diag, 0), 3)}")


if __name__ == "__main__":
    main()
