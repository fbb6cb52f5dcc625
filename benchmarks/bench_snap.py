"""Benchmark: snap on held-out phantoms — CD, HD, thickness error, |Jac|, skew, run time.

Usage: python benchmarks/bench_snap.py MODEL DATA_DIR [--limit N] [--roi labels|locator]
MODEL is a training run folder (best.pt), a model.pt or ``shipped:snap-vol``; DATA_DIR a
dataset of cases never used in training. The crop centre is the labels' bounding-box centre
(``--roi labels``, as in training) or the shipped locator's (``--roi locator``: the run time
then includes it). RT = read + (locate) + preprocess + snap. Prints one row per case, then
mean ± std, beside the undeformed template placed at the same centre.
"""

from __future__ import annotations

import argparse
import time

import numpy as np

from snaptune.evaluate import quality_report, surface_distances, thickness_error
from snaptune.io.dataset import list_cases, read_case
from snaptune.io.image import read_image
from snaptune.locate import load_locator, locate_root
from snaptune.io.dataset import root_centre
from snaptune.models import shipped_model
from snaptune.snap.inference import load_model, predict


def model_from_arg(spec: str):
    """A snap model from a run folder, a model.pt or ``shipped:NAME``."""
    return load_model(shipped_model(spec[8:]) if spec.startswith("shipped:") else spec)


def base_points(mesh):
    return {c.name: mesh.points[np.unique(c.base_faces)] for c in mesh.components}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("model")
    parser.add_argument("data")
    parser.add_argument("--limit", type=int, default=0)
    parser.add_argument("--roi", choices=["labels", "locator"], default="labels")
    args = parser.parse_args()
    model = model_from_arg(args.model)
    locator = load_locator() if args.roi == "locator" else None
    rows = {"snap": [], "template": []}
    cases = list_cases(args.data)[: args.limit or None]
    for folder in cases:
        case = read_case(folder)
        t0 = time.perf_counter()
        image, grid = read_image(case.image)
        centre = root_centre(case.labels) if locator is None else locate_root(image, grid, locator).centre_mm
        mesh, _ = predict(model, image, grid, centre)
        seconds = time.perf_counter() - t0
        undeformed, _ = predict_identity(model, centre)
        for name, m in (("snap", mesh), ("template", undeformed)):
            d = surface_distances(base_points(m), case.labels)["mean"]
            q = quality_report(m)["all"]
            rows[name].append([d["cd"], d["hd"], thickness_error(m.points, model.template)["mean"], q["scaled_jacobian_mean"], q["scaled_jacobian_min"], q["skew_mean"], q["inverted"], seconds])
        print(f"{folder.name}: snap CD {rows['snap'][-1][0]:.3f} mm HD {rows['snap'][-1][1]:.2f} mm, template CD {rows['template'][-1][0]:.3f} mm, {seconds:.2f} s")
    names = ["CD mm", "HD mm", "thick err mm", "|Jac| mean", "|Jac| min", "skew", "inverted", "RT s"]
    for name, r in rows.items():
        a = np.array(r)
        print(f"{name:9s} " + "  ".join(f"{n} {a[:, i].mean():.3f}±{a[:, i].std():.3f}" for i, n in enumerate(names)))


def predict_identity(model, centre):
    """The undeformed template placed like the prediction (the untrained network's output)."""
    crop = model.reference_crop(centre)
    v0 = model.initial_vertices(crop)
    return model.template.copy(points=crop.voxel_to_world(v0.double()).numpy()), crop


if __name__ == "__main__":
    main()
