"""Export formats: .inp structure, surfaces, USD; checked with independent readers."""

import re

import meshio
import numpy as np
import pytest

from snaptune.export import ExportConfig, Material, export_mesh
from snaptune.io import read_usd_parts
from snaptune.io.inp import inp_text
from snaptune.mesh import surface_triangles


def test_inp_structure(template):
    text = inp_text(template)
    lines = text.splitlines()
    assert max(len(line) for line in lines) <= 132  # CalculiX's card width
    assert re.findall(r"\*ELEMENT, TYPE=(\w+), ELSET=(\w+)", text) == [
        ("C3D8", "AORTA"), ("C3D8", "LEAFLET_1"), ("C3D8", "LEAFLET_2"), ("C3D8", "LEAFLET_3"), ("C3D8", "LV")
    ]
    for part in ("AORTA", "LEAFLET_1", "LEAFLET_2", "LEAFLET_3", "LV"):
        assert f"*MATERIAL, NAME=M_{part}" in text
        assert f"*SOLID SECTION, ELSET={part}, MATERIAL=M_{part}" in text
    for nset in ("AORTA_DISTAL_RING", "LV_BASE_RING", "LEAFLET_1_ATTACHMENT"):
        assert f"*NSET, NSET={nset}" in text
    for surf in ("LEAFLET_1_VENTRICULAR", "LEAFLET_2_VENTRICULAR", "LEAFLET_3_VENTRICULAR"):
        assert f"*SURFACE, NAME={surf}, TYPE=ELEMENT" in text
    node_block = text.split("*NODE, NSET=NALL\n")[1].split("*ELEMENT")[0].strip().splitlines()
    assert len(node_block) == template.n_points
    assert all(len(field.strip()) <= 20 for line in node_block for field in line.split(","))


def test_inp_read_back_by_meshio(template, tmp_path):
    """meshio's independent Abaqus reader recovers our points, cells and sets."""
    path = export_mesh(template, "inp", tmp_path / "m.inp")[0]
    raw = meshio.read(path, file_format="abaqus")
    assert np.allclose(raw.points, template.points, atol=1e-7)
    hexes = np.concatenate([c.data for c in raw.cells if c.type == "hexahedron"])
    ours = np.concatenate([template.blocks[0].nodes[template.component == k] for k in range(5)])
    assert np.array_equal(hexes, ours)
    assert set(raw.point_sets) >= {"AORTA_DISTAL_RING", "LV_BASE_RING"}
    assert len(raw.point_sets["AORTA_DISTAL_RING"]) == len(template.node_sets["aorta_distal_ring"])


def test_inp_options_and_materials(mixed_mesh):
    cfg = ExportConfig(hex_element="C3D8I", materials={"wall": Material(youngs_modulus=7.5, poissons_ratio=0.3)})
    text = inp_text(mixed_mesh, cfg.materials, cfg.hex_element)
    assert "*ELEMENT, TYPE=C3D8I, ELSET=WALL" in text and "*ELEMENT, TYPE=C3D4, ELSET=CALCIUM_1" in text
    assert "7.5, 0.3" in text and "12.6, 0.3" in text  # override and the calcium default
    with pytest.raises(ValueError, match="hex element type"):
        inp_text(mixed_mesh, hex_type="C3D20")


@pytest.mark.parametrize("fmt", ["stl", "obj", "ply"])
def test_part_surfaces_are_closed_and_outward(template, tmp_path, fmt):
    files = export_mesh(template, fmt, tmp_path / "surf")
    assert [f.name for f in files] == [f"{c}.{fmt}" for c in template.component_names]
    for f in files:
        surf = meshio.read(f)
        tris = surf.cells_dict["triangle"]
        edges = np.sort(np.concatenate([tris[:, [0, 1]], tris[:, [1, 2]], tris[:, [2, 0]]]), axis=1)
        _, counts = np.unique(edges, axis=0, return_counts=True)
        assert np.all(counts == 2)  # watertight
        p = surf.points[tris]
        volume = np.einsum("ij,ij->i", p[:, 0], np.cross(p[:, 1], p[:, 2])).sum() / 6.0
        assert volume > 0  # outward winding encloses a positive volume


def test_usd_stage(template, tmp_path):
    from pxr import Usd, UsdGeom

    path = export_mesh(template, "usd", tmp_path / "root.usda")[0]
    stage = Usd.Stage.Open(str(path))
    assert UsdGeom.GetStageMetersPerUnit(stage) == pytest.approx(0.001)
    assert UsdGeom.GetStageUpAxis(stage) == UsdGeom.Tokens.z
    parts = read_usd_parts(path)
    assert sorted(parts) == sorted(template.component_names)
    pts, tris = parts["aorta"]
    surface = surface_triangles(template, np.flatnonzero(template.component == 0))
    on_surface = np.unique(surface)
    assert len(pts) == len(on_surface) and len(tris) == len(surface)
    assert np.abs(np.sort(pts, axis=0) - np.sort(template.points[on_surface], axis=0)).max() < 1e-4  # float32


def test_bad_export_requests(template, tmp_path):
    with pytest.raises(ValueError, match="unknown export format"):
        export_mesh(template, "step", tmp_path / "x.step")
    with pytest.raises(ValueError, match="folder"):
        export_mesh(template, "stl", tmp_path / "x.stl")
    with pytest.raises(ValueError, match=".usd"):
        export_mesh(template, "usd", tmp_path / "x.obj")
    assert list(tmp_path.iterdir()) == []
