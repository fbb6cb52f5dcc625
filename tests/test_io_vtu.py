"""Lossless VTU round trip, atomic writes and clear errors on bad files."""

import json

import meshio
import numpy as np
import pytest

from snaptune.io import MeshReadError, read_provenance, read_vtu, write_vtu
from snaptune.io.atomic import atomic_paths
from snaptune.io.vtu import sidecar_path


def assert_same_mesh(a, b):
    assert np.array_equal(a.points, b.points)  # bit-exact float64
    assert [blk.type for blk in a.blocks] == [blk.type for blk in b.blocks]
    for x, y in zip(a.blocks, b.blocks):
        assert np.array_equal(x.nodes, y.nodes)
    assert np.array_equal(a.component, b.component) and b.component.dtype == np.int32
    assert np.array_equal(a.thickness_dir, b.thickness_dir)
    assert [(c.name, c.kind) for c in a.components] == [(c.name, c.kind) for c in b.components]
    for x, y in zip(a.components, b.components):
        assert np.array_equal(x.base_faces, y.base_faces)
    assert a.node_sets.keys() == b.node_sets.keys()
    for k in a.node_sets:
        assert np.array_equal(a.node_sets[k], b.node_sets[k])
    assert a.surfaces.keys() == b.surfaces.keys()
    for k in a.surfaces:
        assert np.array_equal(a.surfaces[k], b.surfaces[k])


@pytest.mark.parametrize("which", ["template", "mixed_mesh"])
def test_round_trip_every_field(which, request, tmp_path):
    mesh = request.getfixturevalue(which)
    path = write_vtu(mesh, tmp_path / "m.vtu", {"seed": 7})
    assert_same_mesh(mesh, read_vtu(path))
    assert read_provenance(path) == {"seed": 7}


def test_vtu_is_plain_vtk_for_viewers(template, tmp_path):
    path = write_vtu(template, tmp_path / "m.vtu")
    raw = meshio.read(path)  # an independent reader sees the parts as cell data
    comp = np.concatenate(raw.cell_data["component"])
    assert comp.dtype == np.int32 and set(comp.tolist()) == {0, 1, 2, 3, 4}
    assert "nset:aorta_distal_ring" in raw.point_data


def test_vtu_without_sidecar_still_reads(mixed_mesh, tmp_path):
    path = write_vtu(mixed_mesh, tmp_path / "m.vtu")
    sidecar_path(path).unlink()
    mesh = read_vtu(path)
    assert mesh.component_names == ["component_0", "component_1"]
    assert mesh.node_sets["bottom"].tolist() == [0, 1, 2, 3]


def test_failed_write_leaves_nothing(mixed_mesh, tmp_path):
    target = tmp_path / "out.vtu"
    with pytest.raises(RuntimeError):
        with atomic_paths(target, sidecar_path(target)) as (tmp, _):
            tmp.write_text("partial")
            raise RuntimeError("crash while writing")
    assert list(tmp_path.iterdir()) == []
    # an existing file survives a failed rewrite untouched
    write_vtu(mixed_mesh, target)
    before = target.read_bytes()
    broken = mixed_mesh.copy()
    broken.thickness_dir = np.zeros((1, 3))  # wrong length: meshio refuses mid-write
    with pytest.raises(Exception):
        write_vtu(broken, target)
    assert target.read_bytes() == before
    assert sorted(p.name for p in tmp_path.iterdir()) == ["out.vtu", "out.vtu.json"]


def test_bad_files_give_one_line_errors(tmp_path, mixed_mesh):
    with pytest.raises(MeshReadError, match="does not exist"):
        read_vtu(tmp_path / "missing.vtu")
    garbage = tmp_path / "garbage.vtu"
    garbage.write_bytes(b"\x00\x01 definitely not xml")
    with pytest.raises(MeshReadError, match="not a readable VTU mesh") as info:
        read_vtu(garbage)
    assert "\n" not in str(info.value)
    path = write_vtu(mixed_mesh, tmp_path / "ok.vtu")
    sidecar_path(path).write_text("{broken json")
    with pytest.raises(MeshReadError, match="not valid JSON"):
        read_vtu(path)
    meta = {"format": "snaptune-mesh", "components": [{"name": "a", "kind": "tissue", "base_faces": []}], "node_sets": {}, "surfaces": {}}
    sidecar_path(path).write_text(json.dumps(meta))  # says one component, cells use two
    with pytest.raises(MeshReadError, match="inconsistent"):
        read_vtu(path)
