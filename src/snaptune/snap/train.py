"""Training loop of the snap network with checkpoints, exact resume and logs.

``RUN_DIR`` receives ``config.json`` (the TrainConfig, versions, split, device, world size),
``last.pt`` (model, optimiser, step, epoch, random states — written atomically every
``checkpoint_every`` steps and at the end), ``best.pt`` (lowest validation chamfer distance),
``log.csv`` (one row a step: epoch, loss, chamfer, regulariser, validation CD when evaluated,
learning rate, seconds) and ``tb/`` (the same numbers for TensorBoard). ``resume``
continues from ``last.pt`` at the same step with the same random streams, so a resumed run
follows the uninterrupted one (same losses; parameters equal to float32 rounding).
"""

from __future__ import annotations

import json
import time
from pathlib import Path

import numpy as np
import torch
from tqdm import tqdm

from ..config import provenance
from ..geometry.distance import chamfer
from ..io.atomic import write_text_atomic
from ..training import RunLog, init_distributed, learning_rate, load_checkpoint, resolve_device, save_checkpoint
from .config import TrainConfig
from .data import TrainingCase, draw_crop, load_cases, split
from .model import REFERENCE_SIZE, SnapModel
from .widen import widen_state

LOG_FIELDS = ["step", "epoch", "loss", "chamfer_mm2", "reg", "val_cd_mm", "lr", "seconds"]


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
            v = model(x.to(model.device), crop)[0][0]
            per_class = [
                float(chamfer(v[nodes], case.labels[name].to(v.device), squared=False))
                for name, nodes in zip(model.classes, model.base_nodes)
                if name in case.labels
            ]
            values.append(np.mean(per_class))
    model.train()
    return float(np.mean(values))


def init_weights(model: SnapModel, state: dict, source: str) -> None:
    """Load ``state`` into ``model``: a new affine head may be missing (it starts at the identity), and a
    checkpoint of a base width that divides this network's is widened function-preservingly (:mod:`.widen`)."""
    hint = "use one trained with the same levels and deep_supervision and a base_width that divides this one"
    try:
        missing, unexpected = model.load_state_dict(widen_state(state, model.net), strict=False)
    except (RuntimeError, ValueError) as err:  # a tensor of another shape
        raise ValueError(f"init checkpoint {source} does not fit this network ({str(err).splitlines()[-1].strip()}); {hint}") from None
    missing = [k for k in missing if not k.startswith("net.affine.")]
    if missing or unexpected:
        raise ValueError(f"init checkpoint {source} does not fit this network (missing {missing[:3]}, unexpected {unexpected[:3]}); {hint}")


def train(
    cfg: TrainConfig,
    data_dir: str | Path,
    run_dir: str | Path,
    resume: bool = False,
    max_steps: int | None = None,
    progress: bool = True,
    device: str = "cpu",
) -> dict:
    """Train (or resume) and return {"step", "best_val_cd_mm", "last_val_cd_mm"}.

    Under ``torchrun --nproc_per_node N`` every rank draws its own crops (seed, rank) and the
    gradients are averaged (DDP; effective batch N); rank 0 validates, logs and checkpoints.
    """
    run_dir = Path(run_dir)
    rank, world, dev = init_distributed(resolve_device(device))
    torch.manual_seed(cfg.seed)
    cases = load_cases(data_dir)
    by_name = {c.name: c for c in cases}
    train_names, val_names = split(sorted(by_name), data_dir, cfg.val_fraction, cfg.seed)
    train_cases, val_cases = [by_name[n] for n in train_names], [by_name[n] for n in val_names]
    model = SnapModel(cfg, dev)
    if cfg.init is not None:
        init_weights(model, load_checkpoint(cfg.init, "init checkpoint")["model"], cfg.init)
    net = model.net
    if world > 1:
        net = torch.nn.parallel.DistributedDataParallel(model.net, device_ids=[dev.index] if dev.type == "cuda" else None)
    optimiser = torch.optim.Adam(model.parameters(), lr=cfg.lr)
    rng = np.random.default_rng(cfg.seed if rank == 0 else [cfg.seed, rank])
    step, epoch, best = 0, 0, float("inf")
    last = run_dir / "last.pt"
    if resume:
        state = load_checkpoint(last, "cannot resume: checkpoint")
        model.load_state_dict(state["model"])
        optimiser.load_state_dict(state["optimiser"])
        step, epoch, best = state["step"], state["epoch"], state["best_val_cd_mm"]
        if rank == 0:
            rng.bit_generator.state = state["numpy_rng"]
            torch.set_rng_state(state["torch_rng"])
        else:
            rng = np.random.default_rng([cfg.seed, rank, step])
    elif rank == 0:
        run_dir.mkdir(parents=True, exist_ok=True)
        write_text_atomic(run_dir / "config.json", json.dumps(provenance(cfg, train=train_names, val=val_names, device=str(dev), world_size=world), indent=2))
    per_epoch = cfg.steps_per_epoch or len(train_cases)
    total = cfg.epochs * per_epoch if max_steps is None else min(max_steps, cfg.epochs * per_epoch)
    spacing = cfg.crop_mm / REFERENCE_SIZE
    log = RunLog(run_dir, LOG_FIELDS, step if resume else None) if rank == 0 else None
    bar = tqdm(total=total, initial=step, desc=f"train {cfg.mode}", unit="step", disable=not progress or rank != 0)
    last_val = float("nan")

    def checkpoint(path: Path) -> None:
        save_checkpoint(path, {
            "kind": "snap", "model": model.state_dict(), "optimiser": optimiser.state_dict(), "step": step, "epoch": epoch,
            "best_val_cd_mm": best, "numpy_rng": rng.bit_generator.state, "torch_rng": torch.get_rng_state(),
            "config": json.loads(cfg.model_dump_json()),
        })

    model.train()
    while step < total:
        t0 = time.perf_counter()
        case = train_cases[int(rng.integers(len(train_cases)))]
        x, crop, labels = draw_crop(case, cfg, rng, spacing)
        loss, parts = model.loss(*model(x.to(dev), crop, net=net), labels)
        optimiser.zero_grad()
        loss.backward()
        lr = learning_rate(cfg.lr, cfg.lr_schedule, step, cfg.epochs * per_epoch)
        for group in optimiser.param_groups:
            group["lr"] = lr
        optimiser.step()
        step += 1
        val = None
        if step % per_epoch == 0:
            epoch += 1
            if rank == 0:
                val = last_val = validation_cd(model, val_cases)
                if last_val < best:
                    best = last_val
                    checkpoint(run_dir / "best.pt")
        if rank == 0:
            log.write(step, epoch=epoch, loss=loss.item(), chamfer_mm2=parts["chamfer"], reg=parts["reg"], val_cd_mm=val, lr=lr, seconds=time.perf_counter() - t0)
            if step % cfg.checkpoint_every == 0 or step == total:
                checkpoint(last)
        bar.set_postfix(loss=f"{loss.item():.3f}", cd=parts["chamfer"])
        bar.update()
    bar.close()
    if log is not None:
        log.close()
    if world > 1:
        torch.distributed.destroy_process_group()
    return {"step": step, "best_val_cd_mm": best, "last_val_cd_mm": last_val}
