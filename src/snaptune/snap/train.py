"""Training loop of the snap network with checkpoints, exact resume and logs.

``RUN_DIR`` receives ``config.json`` (the TrainConfig and versions), ``last.pt`` (model,
optimiser, step, epoch, random states — written atomically every ``checkpoint_every`` steps
and at the end), ``best.pt`` (lowest validation chamfer distance) and ``log.csv`` (one row a
step: epoch, loss, chamfer, regulariser, validation CD when evaluated, seconds). ``resume``
continues from ``last.pt`` at the same step with the same random streams, so a resumed run
follows the uninterrupted one (same losses; parameters equal to float32 rounding).
"""

from __future__ import annotations

import csv
import json
import time
from pathlib import Path

import numpy as np
import torch
from tqdm import tqdm

from ..config import provenance
from ..geometry.distance import chamfer
from ..io.atomic import atomic_paths, write_text_atomic
from .config import TrainConfig
from .data import TrainingCase, draw_crop, load_cases, split
from .model import REFERENCE_SIZE, SnapModel

LOG_FIELDS = ["step", "epoch", "loss", "chamfer_mm2", "reg", "val_cd_mm", "seconds"]


def _save(path: Path, state: dict) -> None:
    with atomic_paths(path) as (tmp,):
        torch.save(state, tmp)


def validation_cd(model: SnapModel, cases: list[TrainingCase]) -> float:
    """Mean over cases and classes of the unsquared symmetric chamfer distance (mm)."""
    if not cases:
        return float("nan")
    model.eval()
    spacing = model.cfg.crop_mm / REFERENCE_SIZE
    values = []
    with torch.no_grad():
        for case in cases:
            x, crop, _ = draw_crop(case, model.cfg, None, spacing)
            v = model(x, crop)[0]
            per_class = [
                float(chamfer(v[nodes], case.labels[name], squared=False))
                for name, nodes in zip(model.classes, model.base_nodes)
                if name in case.labels
            ]
            values.append(np.mean(per_class))
    model.train()
    return float(np.mean(values))


def train(cfg: TrainConfig, data_dir: str | Path, run_dir: str | Path, resume: bool = False, max_steps: int | None = None, progress: bool = True) -> dict:
    """Train (or resume) and return {"step", "best_val_cd_mm", "last_val_cd_mm"}."""
    run_dir = Path(run_dir)
    run_dir.mkdir(parents=True, exist_ok=True)
    torch.manual_seed(cfg.seed)
    cases = load_cases(data_dir)
    by_name = {c.name: c for c in cases}
    train_names, val_names = split(sorted(by_name), data_dir, cfg.val_fraction, cfg.seed)
    train_cases, val_cases = [by_name[n] for n in train_names], [by_name[n] for n in val_names]
    model = SnapModel(cfg)
    optimiser = torch.optim.Adam(model.parameters(), lr=cfg.lr)
    rng = np.random.default_rng(cfg.seed)
    step, epoch, best = 0, 0, float("inf")
    last = run_dir / "last.pt"
    if resume:
        if not last.is_file():
            raise FileNotFoundError(f"cannot resume: {last} does not exist; start without --resume")
        state = torch.load(last, weights_only=False)
        model.load_state_dict(state["model"])
        optimiser.load_state_dict(state["optimiser"])
        step, epoch, best = state["step"], state["epoch"], state["best_val_cd_mm"]
        rng.bit_generator.state = state["numpy_rng"]
        torch.set_rng_state(state["torch_rng"])
    else:
        write_text_atomic(run_dir / "config.json", json.dumps(provenance(cfg, train=train_names, val=val_names), indent=2))
        write_text_atomic(run_dir / "log.csv", ",".join(LOG_FIELDS) + "\n")
    per_epoch = cfg.steps_per_epoch or len(train_cases)
    total = cfg.epochs * per_epoch if max_steps is None else min(max_steps, cfg.epochs * per_epoch)
    spacing = cfg.crop_mm / REFERENCE_SIZE
    bar = tqdm(total=total, initial=step, desc=f"train {cfg.mode}", unit="step", disable=not progress)
    last_val = float("nan")

    def checkpoint(path: Path) -> None:
        _save(path, {
            "model": model.state_dict(), "optimiser": optimiser.state_dict(), "step": step, "epoch": epoch,
            "best_val_cd_mm": best, "numpy_rng": rng.bit_generator.state, "torch_rng": torch.get_rng_state(),
            "config": json.loads(cfg.model_dump_json()),
        })

    model.train()
    with open(run_dir / "log.csv", "a", newline="") as log:
        writer = csv.writer(log)
        while step < total:
            t0 = time.perf_counter()
            case = train_cases[int(rng.integers(len(train_cases)))]
            x, crop, labels = draw_crop(case, cfg, rng, spacing)
            loss, parts = model.loss(model(x, crop), labels)
            optimiser.zero_grad()
            loss.backward()
            optimiser.step()
            step += 1
            val = ""
            if step % per_epoch == 0:
                epoch += 1
                last_val = validation_cd(model, val_cases)
                val = f"{last_val:.4f}"
                if last_val < best:
                    best = last_val
                    checkpoint(run_dir / "best.pt")
            writer.writerow([step, epoch, f"{float(loss.detach()):.5f}", f"{parts['chamfer']:.5f}", f"{parts['reg']:.5f}", val, f"{time.perf_counter() - t0:.3f}"])
            log.flush()
            if step % cfg.checkpoint_every == 0 or step == total:
                checkpoint(last)
            bar.set_postfix(loss=f"{float(loss.detach()):.3f}", cd=parts["chamfer"])
            bar.update()
    bar.close()
    return {"step": step, "best_val_cd_mm": best, "last_val_cd_mm": last_val}
