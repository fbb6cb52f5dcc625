"""The shipped weights: present, small, loadable, documented — and better than the template."""

import numpy as np
import pytest
from typer.testing import CliRunner

from snaptune.cli import app
from snaptune.evaluate import surface_distances
from snaptune.io.dataset import read_case, root_centre
from snaptune.io.image import read_image
from snaptune.locate import load_locator
from snaptune.models import SHIPPED, shipped_model
from conftest import fast_phantoms
from snaptune.snap.inference import load_model, predict


@pytest.fixture(scope="module")
def unseen(tmp_path_factory):
    """Two standard phantoms from a seed no shipped model was trained on."""
    out = fast_phantoms(tmp_path_factory.mktemp("unseen"), 2, 424242, fov=(175.0, 176.0), resolution="standard")
    return [read_case(p) for p in sorted(out.iterdir()) if p.is_dir()]


def test_every_shipped_model_is_there_small_and_has_a_card():
    total = 0
    for name in SHIPPED:
        folder = shipped_model(name)
        card = (folder / "MODEL_CARD.md").read_text(encoding="utf-8")
        assert "command" in card and "data" in card and "Validation" in card
        total += (folder / "model.pt").stat().st_size
    assert total <= 30 * 2**20
    assert isinstance(load_locator().cfg.spacing_mm, float)
    for mode in ("vol", "smooth", "surface"):
        assert load_model(mode=mode).cfg.mode == mode


def _base_points(mesh):
    return {c.name: mesh.points[np.unique(c.base_faces)] for c in mesh.components}


@pytest.mark.parametrize("mode", ["vol", "smooth"])
def test_trained_snap_beats_the_undeformed_template(unseen, mode):
    model = load_model(mode=mode)
    for case in unseen:
        image, grid = read_image(case.image)
        centre = root_centre(case.labels)
        mesh, crop = predict(model, image, grid, centre)
        undeformed = model.template.copy(points=crop.voxel_to_world(model.initial_vertices(crop).double()).numpy())
        snap = surface_distances(_base_points(mesh), case.labels)["mean"]["cd"]
        template = surface_distances(_base_points(undeformed), case.labels)["mean"]["cd"]
        assert snap < 0.8 * template, (case.name, snap, template)


def test_mesh_command_works_with_the_defaults(unseen, tmp_path):
    r = CliRunner().invoke(app, ["mesh", str(unseen[0].image), "--out", str(tmp_path)])
    assert r.exit_code == 0, r.stderr
    assert "[locator]" in r.stdout
    assert (tmp_path / "mesh.inp").is_file() and (tmp_path / "summary.json").is_file()


@pytest.mark.ccx
def test_a_snapped_mesh_runs_in_calculix_unchanged(unseen, tmp_path):
    """Default `snaptune mesh` output -> the valve-opening model in ccx: converges, rings fixed, leaflets move."""
    from snaptune.io.vtu import read_vtu
    from snaptune.pipeline import mesh_ct
    from snaptune.simulate.calculix import run_valve_opening

    mesh_ct(unseen[1].image, tmp_path / "mesh")
    mesh = read_vtu(tmp_path / "mesh" / "mesh.vtu")
    result = run_valve_opening(mesh, tmp_path / "ccx", pressure_mmhg=10.0, nlgeom=True)
    assert "*ERROR" not in result.log and "convergence" in result.log
    u = result.displacement
    assert np.all(u[mesh.node_sets["aorta_distal_ring"]] == 0.0) and np.all(u[mesh.node_sets["lv_base_ring"]] == 0.0)
    for k in (1, 2, 3):
        leaflet = np.unique(mesh.blocks[0].nodes[mesh.component == k])
        assert np.linalg.norm(u[leaflet], axis=1).max() > 1e-2  # mm
