"""Helpers shared by the training loops (snap, locate): checkpoints, learning-rate schedule,
CSV + TensorBoard logs, devices and ``torchrun`` (DDP) process groups."""

from __future__ import annotations

import csv
import math
import os
from pathlib import Path

import torch

from .io.atomic import atomic_paths, write_text_atomic


def save_checkpoint(path: str | Path, state: dict) -> None:
    """``torch.save`` through a temporary file and a rename (never a half-written checkpoint)."""
    with atomic_paths(path) as (tmp,):
        torch.save(state, tmp)


def load_checkpoint(path: str | Path, what: str = "checkpoint") -> dict:
    """The dict saved by :func:`save_checkpoint` (on CPU); one-line error if the file is missing."""
    path = Path(path)
    if not path.is_file():
        raise FileNotFoundError(f"{what} {path} does not exist")
    return torch.load(path, map_location="cpu", weights_only=False)


def learning_rate(base: float, schedule: str, step: int, total: int) -> float:
    """Learning rate of 0-based ``step`` of ``total``: ``constant`` or ``poly`` = base (1 - step/total)^0.9."""
    if schedule == "constant":
        return base
    return base * (1.0 - min(step, total - 1) / total) ** 0.9


class RunLog:
    """One CSV row per step (``log.csv``, header ``fields``) and the same numbers as TensorBoard scalars (``tb/``).

    On resume rows are appended, and TensorBoard events after ``resume_step`` (written after the
    checkpoint that is resumed) are purged, so both logs continue without duplicates.
    """

    def __init__(self, run_dir: str | Path, fields: list[str], resume_step: int | None = None):
        from torch.utils.tensorboard import SummaryWriter

        run_dir = Path(run_dir)
        self.fields = fields
        path = run_dir / "log.csv"
        if resume_step is None:
            write_text_atomic(path, ",".join(fields) + "\n")
        self._file = open(path, "a", newline="")
        self._csv = csv.writer(self._file)
        self._tb = SummaryWriter(str(run_dir / "tb"), purge_step=None if resume_step is None else resume_step + 1)

    def write(self, step: int, **values: float | None) -> None:
        """Log ``values`` (None or NaN: left blank / not sent) for ``step``."""
        row = [step]
        for name in self.fields[1:]:
            v = values.get(name)
            blank = v is None or (isinstance(v, float) and math.isnan(v))
            row.append("" if blank else (v if isinstance(v, int) else f"{v:.6g}"))
            if not blank and name != "epoch":
                self._tb.add_scalar(name, float(v), step)
        self._csv.writerow(row)
        self._file.flush()

    def close(self) -> None:
        self._file.close()
        self._tb.close()


def resolve_device(device: str) -> torch.device:
    """``cpu`` / ``cuda`` / ``cuda:N`` as a torch device; one-line error where CUDA is missing."""
    if device not in ("cpu", "cuda") and not device.startswith("cuda:"):
        raise ValueError(f"unknown device {device!r}; use cpu or cuda")
    if device.startswith("cuda") and not torch.cuda.is_available():
        raise ValueError(f"--device {device}: CUDA is not available here (torch {torch.__version__}); use --device cpu")
    return torch.device(device)


def init_distributed(device: torch.device) -> tuple[int, int, torch.device]:
    """(rank, world size, this rank's device); joins the ``torchrun`` process group when WORLD_SIZE > 1.

    Backend NCCL on CUDA (one GPU per rank: ``cuda:LOCAL_RANK``), Gloo on CPU.
    """
    world = int(os.environ.get("WORLD_SIZE", "1"))
    if world <= 1:
        return 0, 1, device
    import torch.distributed as dist

    local = int(os.environ.get("LOCAL_RANK", "0"))
    if device.type == "cuda":
        device = torch.device("cuda", local)
        torch.cuda.set_device(device)
    if not dist.is_initialized():
        dist.init_process_group("nccl" if device.type == "cuda" else "gloo")
    return dist.get_rank(), world, device
