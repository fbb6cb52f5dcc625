"""Shipped model weights and the helpers that find, load and publish checkpoints.

Folders here (``locator``, ``snap-vol``, ``snap-smooth``, ``snap-surface``) each hold
``model.pt`` (weights + the config they were trained with, no optimiser state) and
``MODEL_CARD.md`` (data, command, time, validation metrics). They are the defaults of
``snaptune mesh``, so meshing works offline right after installation.
"""

from __future__ import annotations

import csv
import json
from importlib import resources
from pathlib import Path

from ..io.atomic import write_text_atomic
from ..training import load_checkpoint, save_checkpoint

SHIPPED = ("locator", "snap-vol", "snap-smooth", "snap-surface")


def shipped_model(name: str) -> Path:
    """Path of a shipped model folder (``name`` one of :data:`SHIPPED`)."""
    if name not in SHIPPED:
        raise ValueError(f"unknown shipped model {name!r}; available: {', '.join(SHIPPED)}")
    return Path(str(resources.files(__package__) / name))


def checkpoint_file(path: str | Path) -> Path:
    """A checkpoint file: ``path`` itself, or ``model.pt`` / ``best.pt`` / ``last.pt`` inside a folder."""
    path = Path(path)
    if path.is_dir():
        return next((path / n for n in ("model.pt", "best.pt", "last.pt") if (path / n).is_file()), path / "model.pt")
    return path


def _run_stats(run_dir: Path) -> dict:
    """Steps, summed step time (s) and the validation columns of a run's log.csv."""
    with open(run_dir / "log.csv", newline="") as f:
        rows = list(csv.DictReader(f))
    stats = {"steps": int(rows[-1]["step"]) if rows else 0, "train_seconds": 0.0}
    stats["train_seconds"] = round(sum(float(r.get("seconds") or 0.0) for r in rows), 1)
    return stats


def ship_model(run_dir: str | Path, dest: str | Path, title: str, command: str, data: str, metrics: dict) -> Path:
    """Publish a run's checkpoint (``run_dir``: its folder — best.pt — or one checkpoint file in it)
    as ``dest/model.pt`` + ``dest/MODEL_CARD.md``."""
    run_dir, dest = Path(run_dir), Path(dest)
    state = load_checkpoint(checkpoint_file(run_dir), "run checkpoint")
    run_dir = run_dir.parent if run_dir.is_file() else run_dir
    slim = {k: state[k] for k in ("model", "config", "step") if k in state}
    slim["kind"] = state.get("kind", "snap")
    if slim.get("config", {}).get("init"):  # keep no path of the training machine: run folder / file only
        init = Path(slim["config"]["init"])
        slim["config"] = {**slim["config"], "init": f"{init.parent.name}/{init.name}"}
    save_checkpoint(dest / "model.pt", slim)
    config = json.loads((run_dir / "config.json").read_text()) if (run_dir / "config.json").is_file() else {}
    stats = _run_stats(run_dir)
    lines = [
        f"# {title}", "",
        f"- data: {data}",
        f"- command: `{command}`",
        f"- checkpoint step: {state.get('step')} (run length {stats['steps']} steps, {stats['train_seconds'] / 60:.1f} min of step time)",
        f"- software: {json.dumps(config.get('versions', {}))}", "",
        "## Validation", "",
        *[f"- {k}: {v}" for k, v in metrics.items()], "",
        "## Config", "", "```json", json.dumps(slim.get("config", {}), indent=2), "```", "",
    ]
    write_text_atomic(dest / "MODEL_CARD.md", "\n".join(lines))
    return dest
