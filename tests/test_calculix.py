"""The exported model runs in the real CalculiX solver (ccx), unchanged."""

import shutil

import numpy as np
import pytest

from snaptune.io.inp import write_inp
from snaptune.simulate import SimulationError, run_valve_opening
from snaptune.simulate.calculix import run_ccx, valve_opening_step



def setup_module():
    assert shutil.which("ccx"), "CalculiX 'ccx' is required: `make test` installs Debian's calculix-ccx as root"


def test_valve_opening_runs_and_converges(template, tmp_path):
    """The standard template, exported as it is, with fixed rings and leaflet pressure."""
    result = run_valve_opening(template, tmp_path, pressure_mmhg=10.0, nlgeom=True)
    assert "*ERROR" not in result.log and "convergence" in result.log
    u = result.displacement
    assert np.all(u[template.node_sets["aorta_distal_ring"]] == 0.0)
    assert np.all(u[template.node_sets["lv_base_ring"]] == 0.0)
    for k in (1, 2, 3):
        leaflet = np.unique(template.blocks[0].nodes[template.component == k])
        moving = np.linalg.norm(u[leaflet], axis=1)
        assert moving.max() > 1e-2  # mm
        assert u[leaflet, 2].mean() > 0  # pushed from the ventricle towards the aorta: opening
    assert result.frd.stat().st_size > 0


def test_linear_step_agrees_for_small_load(coarse_template, tmp_path):
    small = 0.5  # mmHg: geometric nonlinearity negligible
    lin = run_valve_opening(coarse_template, tmp_path / "lin", pressure_mmhg=small, nlgeom=False)
    nl = run_valve_opening(coarse_template, tmp_path / "nl", pressure_mmhg=small, nlgeom=True)
    rel = np.linalg.norm(lin.displacement - nl.displacement) / np.linalg.norm(nl.displacement)
    assert rel < 0.05


def test_rejected_input_is_detected(coarse_template, tmp_path):
    """ccx exits 0 after rejecting an input; the runner must still fail."""
    step = valve_opening_step(coarse_template).replace("LEAFLET_1_VENTRICULAR", "NO_SUCH_SURFACE")
    inp = write_inp(coarse_template, tmp_path / "broken.inp", step=step)
    with pytest.raises(SimulationError, match="CalculiX"):
        run_ccx(inp)
