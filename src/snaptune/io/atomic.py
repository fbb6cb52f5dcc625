"""Atomic file output: write to a temporary file beside the target, then rename.

A crash or an exception while writing never leaves a half-written file under the target
name: either the old file (or nothing) or the complete new file is there.
"""

from __future__ import annotations

import contextlib
import os
import tempfile
from collections.abc import Iterator
from pathlib import Path


def _umask() -> int:
    current = os.umask(0)
    os.umask(current)
    return current


@contextlib.contextmanager
def atomic_paths(*targets: str | Path) -> Iterator[list[Path]]:
    """Yield temporary paths (same folder and suffix as each target); rename all on success.

    If the block raises, every temporary file is removed and the targets are untouched.
    """
    targets = [Path(t) for t in targets]
    temps: list[Path] = []
    try:
        for t in targets:
            t.parent.mkdir(parents=True, exist_ok=True)
            fd, name = tempfile.mkstemp(prefix=f".{t.stem}.", suffix="".join(t.suffixes) or ".tmp", dir=t.parent)
            os.close(fd)
            temps.append(Path(name))
        yield temps
        mode = 0o666 & ~_umask()
        for tmp, t in zip(temps, targets):
            os.chmod(tmp, mode)  # mkstemp creates 0600; give the file the usual permissions
            os.replace(tmp, t)
    finally:
        for tmp in temps:
            if tmp.exists():
                tmp.unlink()


def write_text_atomic(path: str | Path, text: str) -> Path:
    """Write ``text`` to ``path`` atomically and return the path."""
    with atomic_paths(path) as (tmp,):
        tmp.write_text(text, encoding="utf-8")
    return Path(path)
