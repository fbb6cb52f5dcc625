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


def test_section_of_a_sphere_is_a_circle_in_every_plane():
    import pyvista as pv

    from snaptune.report.slices import PLANES, section_segments

    centre = np.array([12.0, -30.0, 55.0])
    sphere = pv.Sphere(radius=10.0, center=centre, theta_resolution=60, phi_resolution=60).triangulate()
    tris = np.asarray(sphere.faces).reshape(-1, 4)[:, 1:]
    for plane in PLANES:
        seg = section_segments(np.asarray(sphere.points), tris, centre + [0.0, 0.0, 0.0], plane, size_mm=100.0, pixel_mm=0.5)
        r = np.linalg.norm(seg.reshape(-1, 2) - (200 - 1) / 2.0, axis=1) * 0.5  # mm
        assert len(seg) > 50 and np.all(np.abs(r - 10.0) < 0.1)
    # a plane that misses the sphere cuts nothing
    assert len(section_segments(np.asarray(sphere.points), tris, centre + [0.0, 0.0, 11.0], "axial")) == 0
