r"""Training of the locator on a labelled dataset (docs/data-format.md), with checkpoints and resume.

Each case contributes its overview (HU, 4 mm, :func:`.overview.overview`, cached in
``RUN_DIR/overviews.pt``) and its root centre t = centre of the labels' bounding box (world mm).
A training sample is a ``patch``³ grid of overview voxels, randomly rotated and scaled per
axis, with t placed up to ``shift_mm`` off its centre, resampled from the overview (air
outside the scan); with probability 0.7 a random smaller field of view (edges >=
``min_fov_mm``, t inside) is kept and the rest set to air; up to ``distractors`` ellipsoidal
blobs of random HU (stents, contrast-filled veins, metal, fluid) are painted >= 40 mm from t;
HU pass through a random monotone piecewise-linear remap (tissue and contrast levels of other
scanners and phases), then noise and gamma. Domain randomisation: phantoms are simpler than
real chests. The loss is the cross-entropy
between the spatial softmax of the logits and a normalised Gaussian (``sigma_mm``) at t:

    L = - sum_x q(x) log p(x),    q(x) ∝ exp(-|x - t|² / (2 sigma²)).

``RUN_DIR`` receives config.json, log.csv + tb/ (loss, lr, validation error mm, min confidence),
last.pt (every ``checkpoint_every`` steps; ``resume`` continues there) and best.pt / model.pt
(lowest mean validation error; model.pt is what :func:`.locator.load_locator` reads).
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import torch
from tqdm import tqdm

from ..config import provenance
from ..geometry.diffeo import identity_grid
from ..geometry.grid import ImageGrid
from ..io.atomic import write_text_atomic
from ..io.dataset import DatasetError, list_cases, read_case, root_centre
from ..io.image import read_image
from ..phantom.anatomy import rotation_matrix
from ..snap.data import split
from ..snap.preprocess import AIR_HU, resample
from ..training import RunLog, learning_rate, load_checkpoint, save_checkpoint
from .config import LocatorConfig
from .locator import LocatorNet, predict_centre
from .overview import overview, window

LOG_FIELDS = ["step", "loss", "lr", "val_error_mm", "val_max_error_mm", "val_min_confidence"]


def prepare(data_dir: str | Path, spacing: float, progress: bool = True) -> list[dict]:
    """[{"name", "hu" (D, H, W), "grid", "centre"}] for every case of a dataset folder."""
    folders = list_cases(data_dir)
    if not folders:
        raise DatasetError(f"{data_dir} holds no case folders (see docs/data-format.md)")
    out = []
    for folder in tqdm(folders, desc="overviews", unit="case", disable=not progress):
        case = read_case(folder)
        image, grid = read_image(case.image)
        hu, ov = overview(image, grid, spacing)
        out.append({"name": folder.name, "hu": hu.to(torch.int16), "grid": ov, "centre": root_centre(case.labels)})
    return out


def draw_patch(case: dict, cfg: LocatorConfig, rng: np.random.Generator) -> tuple[torch.Tensor, torch.Tensor]:
    """(windowed patch (patch³), target heat map q (patch³, sums to 1)) of one augmented sample."""
    n, s = cfg.patch, cfg.spacing_mm
    rotation = rotation_matrix(rng.uniform(-cfg.rotation_deg, cfg.rotation_deg, 3))
    target = case["centre"]
    spacing = s * (1.0 + rng.uniform(-cfg.scale, cfg.scale, 3))
    grid = ImageGrid.centred(target + rng.uniform(-cfg.shift_mm, cfg.shift_mm, 3), (n,) * 3, spacing, rotation)
    hu = resample(case["hu"].float(), case["grid"], grid)
    t_vox = grid.world_to_voxel(torch.as_tensor(target)).float()  # (x, y, z)
    vox = identity_grid((n,) * 3)
    if rng.random() < 0.7:
        keep = torch.ones((n,) * 3, dtype=torch.bool)
        for axis in range(3):
            length = rng.uniform(cfg.min_fov_mm, n * s) / s
            margin = min(20.0 / s, length / 2.0)
            lo = rng.uniform(float(t_vox[axis]) - length + margin, float(t_vox[axis]) - margin)
            keep &= (vox[..., axis] >= lo) & (vox[..., axis] <= lo + length)
        hu = torch.where(keep, hu, torch.full_like(hu, AIR_HU))
    for _ in range(int(rng.integers(cfg.distractors + 1))):
        hu = _paint_blob(hu, vox, t_vox, rng, 40.0 / s)
    hu = remap_hu(hu, rng, cfg.hu_jitter)
    hu = hu + torch.as_tensor(rng.normal(0.0, rng.uniform(0.0, 30.0), hu.shape), dtype=torch.float32)
    x = window(hu) ** rng.uniform(0.8, 1.25)
    sigma = cfg.sigma_mm / s
    q = torch.exp(-((vox - t_vox) ** 2).sum(-1) / (2.0 * sigma**2))
    return x, q / q.sum()


KNOTS_HU = np.array([-1000.0, -600.0, -150.0, 50.0, 200.0, 400.0, 700.0, 1200.0])


def remap_hu(hu: torch.Tensor, rng: np.random.Generator, jitter: float) -> torch.Tensor:
    """Monotone piecewise-linear HU remap: knots at KNOTS_HU moved by up to ± ``jitter``, then scaled."""
    moved = np.sort(KNOTS_HU + rng.uniform(-jitter, jitter, KNOTS_HU.size)) * rng.uniform(0.9, 1.15)
    flat = hu.reshape(-1).numpy()
    return torch.as_tensor(np.interp(flat, KNOTS_HU, moved, left=None, right=None).astype(np.float32)).reshape(hu.shape) + (
        torch.as_tensor(np.where(flat > KNOTS_HU[-1], flat - KNOTS_HU[-1], 0.0).astype(np.float32)).reshape(hu.shape)
    )


def _paint_blob(hu: torch.Tensor, vox: torch.Tensor, t_vox: torch.Tensor, rng: np.random.Generator, min_distance: float) -> torch.Tensor:
    """One ellipsoid of random size (radii 2-8 voxels) and HU, centred >= min_distance voxels from t."""
    n = hu.shape[0]
    for _ in range(10):
        centre = torch.as_tensor(rng.uniform(0, n - 1, 3), dtype=torch.float32)
        if float((centre - t_vox).norm()) >= min_distance:
            break
    else:
        return hu
    radii = torch.as_tensor(rng.uniform(2.0, 8.0, 3), dtype=torch.float32)
    inside = (((vox - centre) / radii) ** 2).sum(-1) <= 1.0
    return torch.where(inside, torch.full_like(hu, float(rng.uniform(-900.0, 1500.0))), hu)


def heatmap_loss(logits: torch.Tensor, q: torch.Tensor) -> torch.Tensor:
    """Mean over the batch of - sum_x q log softmax(logits)."""
    logp = torch.log_softmax(logits.flatten(1), dim=1)
    return -(q.flatten(1) * logp).sum(1).mean()


def validate(net: LocatorNet, cases: list[dict]) -> tuple[float, float, float]:
    """(mean error mm, max error mm, min confidence) on whole overviews, no augmentation."""
    if not cases:
        return float("nan"), float("nan"), float("nan")
    net.eval()
    errors, confs = [], []
    for case in cases:
        centre, conf = predict_centre(net, case["hu"].float(), case["grid"])
        errors.append(float(np.linalg.norm(centre - case["centre"])))
        confs.append(conf)
    net.train()
    return float(np.mean(errors)), float(np.max(errors)), float(np.min(confs))


def train_locator(cfg: LocatorConfig, data_dir: str | Path, run_dir: str | Path, resume: bool = False, max_steps: int | None = None, progress: bool = True) -> dict:
    """Train (or resume) the locator; returns {"step", "best_val_error_mm", "last_val_error_mm"}."""
    run_dir = Path(run_dir)
    run_dir.mkdir(parents=True, exist_ok=True)
    torch.manual_seed(cfg.seed)
    cache = run_dir / "overviews.pt"
    if cache.is_file():
        cases = torch.load(cache, weights_only=False)
    else:
        cases = prepare(data_dir, cfg.spacing_mm, progress)
        save_checkpoint(cache, cases)
    by_name = {c["name"]: c for c in cases}
    train_names, val_names = split(sorted(by_name), data_dir, cfg.val_fraction, cfg.seed)
    train_cases, val_cases = [by_name[n] for n in train_names], [by_name[n] for n in val_names]
    net = LocatorNet(cfg)
    optimiser = torch.optim.Adam(net.parameters(), lr=cfg.lr)
    rng = np.random.default_rng(cfg.seed)
    step, best = 0, float("inf")
    if resume:
        state = load_checkpoint(run_dir / "last.pt", "cannot resume:")
        net.load_state_dict(state["model"])
        optimiser.load_state_dict(state["optimiser"])
        step, best = state["step"], state["best_val_error_mm"]
        rng.bit_generator.state = state["numpy_rng"]
        torch.set_rng_state(state["torch_rng"])
    else:
        write_text_atomic(run_dir / "config.json", json.dumps(provenance(cfg, train=train_names, val=val_names), indent=2))
    log = RunLog(run_dir, LOG_FIELDS, step if resume else None)
    total = cfg.steps if max_steps is None else min(max_steps, cfg.steps)
    last_val = float("nan")

    def checkpoint(path: Path, **extra) -> None:
        save_checkpoint(path, {
            "kind": "locator", "model": net.state_dict(), "optimiser": optimiser.state_dict(), "step": step,
            "best_val_error_mm": best, "numpy_rng": rng.bit_generator.state, "torch_rng": torch.get_rng_state(),
            "config": json.loads(cfg.model_dump_json()), **extra,
        })

    bar = tqdm(total=total, initial=step, desc="train locator", unit="step", disable=not progress)
    net.train()
    while step < total:
        batch = [draw_patch(train_cases[int(rng.integers(len(train_cases)))], cfg, rng) for _ in range(cfg.batch)]
        loss = heatmap_loss(net(torch.stack([b[0] for b in batch])[:, None]), torch.stack([b[1] for b in batch]))
        optimiser.zero_grad()
        loss.backward()
        lr = learning_rate(cfg.lr, cfg.lr_schedule, step, cfg.steps)
        for group in optimiser.param_groups:
            group["lr"] = lr
        optimiser.step()
        step += 1
        val = {}
        if step % cfg.val_every == 0 or step == total:
            last_val, worst, conf = validate(net, val_cases)
            val = {"val_error_mm": last_val, "val_max_error_mm": worst, "val_min_confidence": conf}
            if last_val < best:
                best = last_val
                checkpoint(run_dir / "best.pt", **val)
        log.write(step, loss=loss.item(), lr=lr, **val)
        if step % cfg.checkpoint_every == 0 or step == total:
            checkpoint(run_dir / "last.pt")
        bar.set_postfix(loss=f"{loss.item():.3f}", val_mm=f"{last_val:.1f}")
        bar.update()
    bar.close()
    log.close()
    return {"step": step, "best_val_error_mm": best, "last_val_error_mm": last_val}
