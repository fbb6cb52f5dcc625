import numpy as np
import pytest

from snaptune.mesh import CellBlock, Component, Mesh, boundary_faces, locate_faces, surface_triangles
from snaptune.mesh.topology import face_nodes

from conftest import UNIT_CUBE


def _cube_mesh(points=UNIT_CUBE):
    return Mesh(points, [CellBlock("hexahedron", [list(range(8))])], [0], [Component("c")])


def test_cube_has_six_outward_boundary_faces():
    faces = boundary_faces(_cube_mesh())[4]
    cell, number, nodes = faces
    assert sorted(number.tolist()) == [1, 2, 3, 4, 5, 6]
    centre = UNIT_CUBE.mean(axis=0)
    for quad in nodes:
        p = UNIT_CUBE[quad]
        normal = np.cross(p[1] - p[0], p[2] - p[0])
        assert np.dot(normal, p.mean(axis=0) - centre) > 0  # points out of the cell


def test_shared_face_is_interior(mixed_mesh):
    faces = boundary_faces(mixed_mesh)
    assert len(faces[4][0]) == 10  # 2 hexes x 6 - 2 shared
    # the tet's base triangle (8, 9, 10) touches the hex top quad but is a triangle: boundary
    assert len(faces[3][0]) == 4
    tris = surface_triangles(mixed_mesh, np.array([2]))
    assert len(tris) == 4


def test_tet_faces_point_outwards(mixed_mesh):
    _, _, tris = boundary_faces(mixed_mesh, np.array([2]))[3]
    p = mixed_mesh.points
    centre = p[mixed_mesh.blocks[1].nodes[0]].mean(axis=0)
    for t in tris:
        n = np.cross(p[t[1]] - p[t[0]], p[t[2]] - p[t[0]])
        assert np.dot(n, p[t].mean(axis=0) - centre) > 0


def test_locate_faces_round_trip(mixed_mesh):
    assert locate_faces(mixed_mesh, np.array([0, 1]), np.array([[3, 2, 1, 0], [7, 6, 5, 4]])).tolist() == [1, 1]
    assert face_nodes(mixed_mesh, np.array([[1, 2]]))[0].tolist() == [8, 9, 10, 11]
    with pytest.raises(ValueError, match="not a face"):
        locate_faces(mixed_mesh, np.array([0]), np.array([[0, 1, 6, 7]]))


@pytest.mark.parametrize(
    "change, message",
    [
        (dict(component=[0, 0]), "component has 2 entries"),
        (dict(component=[0, 0, 5]), "component ids"),
        (dict(node_sets={"x": [99]}), "node set 'x'"),
        (dict(surfaces={"s": [[7, 1]]}), "surface 's'"),
        (dict(points=np.full((13, 3), np.nan)), "NaN"),
    ],
)
def test_validation_names_the_problem(mixed_mesh, change, message):
    fields = dict(
        points=mixed_mesh.points,
        blocks=mixed_mesh.blocks,
        component=mixed_mesh.component,
        components=mixed_mesh.components,
        thickness_dir=mixed_mesh.thickness_dir,
    )
    fields.update(change)
    with pytest.raises(ValueError, match=message):
        Mesh(**fields)


def test_cells_of_type_and_copy(mixed_mesh):
    idx, conn = mixed_mesh.cells_of_type("tetra")
    assert idx.tolist() == [2] and conn.shape == (1, 4)
    moved = mixed_mesh.copy(points=mixed_mesh.points + 1.0)
    assert np.allclose(moved.points - 1.0, mixed_mesh.points)
    moved.blocks[0].nodes[0, 0] = 5
    assert mixed_mesh.blocks[0].nodes[0, 0] == 0  # deep copy
    with pytest.raises(ValueError, match="unsupported cell type"):
        CellBlock("pyramid", [[0, 1, 2, 3, 4]])
    with pytest.raises(KeyError, match="no component"):
        mixed_mesh.component_index("nope")
