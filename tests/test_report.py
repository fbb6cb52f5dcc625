"""Pictures: the overview renders off-screen and shows the parts in their colours."""

import numpy as np
import pytest

from snaptune.report import render_overview, to_pyvista


def test_to_pyvista_keeps_cells_and_parts(template):
    grid = to_pyvista(template)
    assert grid.n_cells == template.n_cells and grid.n_points == template.n_points
    assert np.array_equal(np.asarray(grid.cell_data["component"]), template.component)
    assert grid.volume == pytest.approx(np.sum(grid.compute_cell_sizes()["Volume"]))
    assert np.all(grid.compute_cell_sizes()["Volume"] > 0)


def test_overview_png(template, tmp_path):
    from PIL import Image

    path = render_overview(template, tmp_path / "o.png", "template")
    image = np.asarray(Image.open(path).convert("RGB")).astype(int)
    assert image.shape == (640, 1800, 3)
    # leaflet green (#2ca02c) and LV purple (#9467bd) appear: the parts were drawn
    for colour in ([0x2C, 0xA0, 0x2C], [0x94, 0x67, 0xBD]):
        close = np.abs(image - colour).sum(axis=2) < 60
        assert close.sum() > 500
    assert [p.name for p in tmp_path.iterdir()] == ["o.png"]
