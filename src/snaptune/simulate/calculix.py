"""Valve-opening check with CalculiX: fixed rings, pressure on the leaflets' ventricular side.

:func:`run_valve_opening` exports the mesh as it is (:mod:`snaptune.io.inp`), appends one
static step — both rings (``AORTA_DISTAL_RING``, ``LV_BASE_RING``) fixed in x, y, z and a
uniform pressure on every ``*_VENTRICULAR`` leaflet surface — runs ``ccx`` and reads the
nodal displacements back from the ``.dat`` file. CalculiX exits 0 even when it rejected
the input, so success is judged from its output: no ``*ERROR``, the job finished, (for a
nonlinear step) increments converged, and a displacement table was written.
"""

from __future__ import annotations

import re
import shutil
import subprocess
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..io.inp import set_name, write_inp
from ..mesh.core import Mesh

MMHG_TO_MPA = 133.322e-6


class SimulationError(RuntimeError):
    """CalculiX is missing, rejected the model or did not converge."""


@dataclass
class SimulationResult:
    """Nodal displacements (mm) in point order, the solver log and the files written."""

    displacement: np.ndarray
    log: str
    inp: Path
    dat: Path
    frd: Path

    @property
    def max_displacement(self) -> float:
        return float(np.linalg.norm(self.displacement, axis=1).max())


def valve_opening_step(mesh: Mesh, pressure_mmhg: float = 10.0, nlgeom: bool = True, increments: int = 4) -> str:
    """Abaqus step text: fixed rings and pressure on the leaflets' ventricular surfaces."""
    fixed = [n for n in ("aorta_distal_ring", "lv_base_ring") if n in mesh.node_sets]
    loaded = [n for n in mesh.surfaces if n.startswith("leaflet") and n.endswith("_ventricular")]
    if not fixed or not loaded:
        raise SimulationError("mesh lacks the ring node sets or leaflet ventricular surfaces of a snaptune template")
    dt = 1.0 / increments
    lines = [f"*STEP{', NLGEOM' if nlgeom else ''}, INC=1000", "*STATIC", f"{dt:g}, 1.0, {dt / 100:g}, {dt:g}", "*BOUNDARY"]
    lines += [f"{set_name(n)}, 1, 3" for n in fixed]
    lines.append("*DSLOAD")
    lines += [f"{set_name(n)}, P, {pressure_mmhg * MMHG_TO_MPA:.6g}" for n in loaded]
    lines += ["*NODE PRINT, NSET=NALL", "U", "*NODE FILE", "U", "*END STEP"]
    return "\n".join(lines) + "\n"


def ccx_executable() -> str:
    exe = shutil.which("ccx")
    if exe is None:
        raise SimulationError("CalculiX 'ccx' is not on PATH; install it (Debian: apt-get install calculix-ccx)")
    return exe


def read_dat_displacements(dat: Path, n_points: int) -> np.ndarray:
    """Last displacement table of a CalculiX .dat file as an (n_points, 3) array."""
    text = dat.read_text()
    blocks = re.split(r"\s*displacements \(vx,vy,vz\) for set NALL and time\s+\S+\s*\n", text)
    if len(blocks) < 2:
        raise SimulationError(f"{dat} holds no displacement table")
    disp = np.zeros((n_points, 3))
    for line in blocks[-1].strip().splitlines():
        parts = line.split()
        if len(parts) != 4:
            break
        disp[int(parts[0]) - 1] = [float(v) for v in parts[1:]]
    return disp


def run_ccx(inp: Path, require_convergence: bool = True, timeout_s: float = 600.0) -> str:
    """Run ``ccx`` on ``inp`` (in its folder) and return its log; raise on any sign of failure."""
    inp = Path(inp)
    job = inp.with_suffix("").name
    proc = subprocess.run(
        [ccx_executable(), "-i", job], cwd=inp.parent, capture_output=True, text=True, timeout=timeout_s
    )
    log = proc.stdout + proc.stderr
    log_path = inp.with_suffix(".log")
    log_path.write_text(log)
    if "*ERROR" in log:
        first = next(line for line in log.splitlines() if "*ERROR" in line)
        raise SimulationError(f"CalculiX rejected the model: {first.strip()} (log: {log_path})")
    if "Job finished" not in log:
        raise SimulationError(f"CalculiX did not finish (exit {proc.returncode}); see {log_path}")
    if require_convergence and not re.search(r"^\s*convergence", log, flags=re.M):
        raise SimulationError(f"CalculiX reported no converged increment; see {log_path}")
    return log


def run_valve_opening(
    mesh: Mesh,
    workdir: str | Path,
    pressure_mmhg: float = 10.0,
    nlgeom: bool = True,
    hex_type: str = "C3D8I",
    timeout_s: float = 600.0,
) -> SimulationResult:
    """Export, run ``ccx`` in ``workdir`` and return the displacements."""
    workdir = Path(workdir)
    inp = write_inp(
        mesh, workdir / "valve_opening.inp", hex_type=hex_type, step=valve_opening_step(mesh, pressure_mmhg, nlgeom)
    )
    log = run_ccx(inp, require_convergence=nlgeom, timeout_s=timeout_s)
    dat = inp.with_suffix(".dat")
    return SimulationResult(read_dat_displacements(dat, mesh.n_points), log, inp, dat, inp.with_suffix(".frd"))
