"""The parametric template: anatomy, topology, sets and the quality targets."""

import numpy as np
import pytest
from scipy.sparse import coo_matrix
from scipy.sparse.csgraph import connected_components

from snaptune.config import ConfigError
from snaptune.evaluate import quality_report
from snaptune.template import TemplateParams, build_template


def _n_connected_parts(mesh) -> int:
    """Number of connected pieces when cells sharing a node are connected."""
    nodes = mesh.blocks[0].nodes
    cells = np.repeat(np.arange(len(nodes)), nodes.shape[1])
    incidence = coo_matrix((np.ones(nodes.size), (cells, nodes.reshape(-1))), shape=(len(nodes), mesh.n_points))
    adjacency = (incidence @ incidence.T).tocsr()
    return connected_components(adjacency, directed=False)[0]


def test_quality_targets_per_component(template):
    report = quality_report(template)
    for name in ("aorta", "leaflet_1", "leaflet_2", "leaflet_3", "lv"):
        q = report[name]
        assert q["inverted"] == 0, name
        assert q["scaled_jacobian_min"] >= 0.3, name
        assert q["scaled_jacobian_mean"] >= 0.85, name
        assert q["skew_mean"] <= 0.3, name


def test_components_and_resolution(template):
    assert template.component_names == ["aorta", "leaflet_1", "leaflet_2", "leaflet_3", "lv"]
    res = TemplateParams().cells()
    assert res.wall_layers >= 2 and res.leaflet_arc_cells >= 10 and res.leaflet_radial_cells >= 10
    for k in (1, 2, 3):
        assert np.sum(template.component == k) >= 100
    assert res.wall_layers + res.lv_extra_layers >= 3


def test_one_connected_model_with_shared_attachment_nodes(template):
    assert _n_connected_parts(template) == 1
    wall_nodes = np.unique(template.blocks[0].nodes[template.component == 0])
    for k in (1, 2, 3):
        attach = template.node_sets[f"leaflet_{k}_attachment"]
        leaflet_nodes = np.unique(template.blocks[0].nodes[template.component == k])
        assert np.isin(attach, wall_nodes).all() and np.isin(attach, leaflet_nodes).all()
        # removing the shared nodes' wall would disconnect the leaflet: it hangs only there
        shared = np.intersect1d(leaflet_nodes, wall_nodes)
        assert set(shared) == set(attach)
    # the LV shares the whole bottom row of the wall (every column, every wall layer)
    lv_nodes = np.unique(template.blocks[0].nodes[template.component == 4])
    shared = np.intersect1d(lv_nodes, wall_nodes)
    p = TemplateParams()
    n_cols = p.n_leaflets * (p.cells().leaflet_arc_cells + 1)
    assert len(shared) == n_cols * (p.cells().wall_layers + 1)
    assert np.allclose(template.points[shared, 2], -p.root_base_height)


def test_anatomical_dimensions(template):
    p = TemplateParams()
    pts = template.points
    wall = np.unique(template.blocks[0].nodes[template.component == 0])
    z = pts[wall, 2]
    assert z.max() - p.sinus_height >= 25.0  # at least 25 mm of ascending aorta
    lumen = np.unique(template.components[0].base_faces)
    r = np.linalg.norm(pts[lumen, :2], axis=1)
    at_annulus = np.abs(pts[lumen, 2]) < 0.5
    assert np.median(r[at_annulus]) == pytest.approx(p.annulus_diameter / 2, abs=0.3)
    mid_sinus = np.abs(pts[lumen, 2] - p.sinus_height / 2) < 1.0
    assert r[mid_sinus].max() > p.annulus_diameter / 2 + 0.8 * p.sinus_depth  # sinus bulges
    report = quality_report(template)
    assert report["aorta"]["thickness_mm_mean"] == pytest.approx(p.wall_thickness, abs=0.1)
    assert report["lv"]["thickness_mm_mean"] == pytest.approx(p.lv_wall_thickness, abs=0.2)
    for k in (1, 2, 3):
        assert report[f"leaflet_{k}"]["thickness_mm_mean"] == pytest.approx(p.leaflet_thickness, abs=0.1)
    lv = np.unique(template.blocks[0].nodes[template.component == 4])
    assert pts[lv, 2].max() <= -p.root_base_height + 1e-9  # the LV lies below the root


def test_leaflets_close_the_valve(template):
    """Closed configuration: free edges reach the axis, neighbours do not overlap."""
    p = TemplateParams()
    pts = template.points
    for k in (1, 2, 3):
        nodes = np.unique(template.blocks[0].nodes[template.component == k])
        radial = np.linalg.norm(pts[nodes, :2], axis=1)
        assert radial.min() < p.free_edge_inset + p.coaptation_gap  # reaches the centre
        top = pts[nodes, 2].max()
        assert top <= p.commissure_height + p.leaflet_thickness + 0.5
    # seen from above, each leaflet stays in its own 120-degree sector (no overlap)
    for k in (1, 2, 3):
        nodes = np.unique(template.blocks[0].nodes[template.component == k])
        nodes = nodes[np.linalg.norm(pts[nodes, :2], axis=1) > 3.0]
        angle = np.degrees(np.arctan2(pts[nodes, 1], pts[nodes, 0]))
        centre = -60.0 + 120.0 * (k - 1) + 60.0
        offset = (angle - centre + 180.0) % 360.0 - 180.0
        assert np.abs(offset).max() < 60.0


def test_base_surfaces_sets_and_thickness_directions(template):
    pts = template.points
    for comp in template.components:
        assert len(comp.base_faces) > 0
    # lumen normals point into the blood (towards the axis)
    quads = template.components[0].base_faces
    q = pts[quads]
    normal = np.cross(q[:, 1] - q[:, 0], q[:, 2] - q[:, 0])
    inward = -q.mean(axis=1)
    inward[:, 2] = 0.0
    assert np.mean(np.sum(normal * inward, axis=1) > 0) > 0.99
    # ventricular side of a leaflet faces the LV (downwards on average)
    leaf = pts[template.components[1].base_faces]
    n = np.cross(leaf[:, 1] - leaf[:, 0], leaf[:, 2] - leaf[:, 0])
    assert n[:, 2].mean() < 0
    # node sets: rings at the two ends
    top = template.node_sets["aorta_distal_ring"]
    assert np.allclose(pts[top, 2], pts[:, 2].max())
    bottom = template.node_sets["lv_base_ring"]
    endo_ring = np.intersect1d(bottom, template.components[4].base_faces)
    centred = pts[endo_ring] - pts[endo_ring].mean(axis=0)
    assert np.linalg.svd(centred, compute_uv=False)[-1] < 1e-9  # the endocardial cut is planar
    lv_nodes = np.unique(template.blocks[0].nodes[template.component == 4])
    assert np.isin(bottom, lv_nodes).all() and pts[endo_ring, 2].max() < -20.0
    for k in (1, 2, 3):
        assert len(template.surfaces[f"leaflet_{k}_ventricular"]) == len(template.components[k].base_faces)
    assert {"aorta_lumen", "lv_endocardium"} <= set(template.surfaces)
    # thickness directions are unit vectors; the wall's is (nearly) radial
    d = template.thickness_dir
    assert np.allclose(np.linalg.norm(d, axis=1), 1.0)
    wall = template.component == 0
    centres = pts[template.blocks[0].nodes[wall]].mean(axis=1)
    radial = centres.copy()
    radial[:, 2] = 0
    radial /= np.linalg.norm(radial, axis=1, keepdims=True)
    assert np.median(np.abs(np.sum(d[wall] * radial, axis=1))) > 0.95


def test_deterministic(template):
    again = build_template(TemplateParams())
    assert np.array_equal(again.points, template.points)
    assert np.array_equal(again.blocks[0].nodes, template.blocks[0].nodes)


@pytest.mark.parametrize("variant", ["tricuspid", "bicuspid"])
@pytest.mark.parametrize("resolution", ["coarse", "standard", "fine"])
def test_all_variants_and_resolutions_are_valid(variant, resolution):
    mesh = build_template(TemplateParams(variant=variant, resolution=resolution))
    report = quality_report(mesh)
    assert report["all"]["inverted"] == 0
    assert report["all"]["scaled_jacobian_min"] >= 0.3
    n_leaflets = 3 if variant == "tricuspid" else 2
    assert sum(name.startswith("leaflet") for name in mesh.component_names) == n_leaflets
    assert _n_connected_parts(mesh) == 1


def test_random_anatomies_have_no_inverted_cells():
    """Parameters drawn across plausible adult anatomy all give valid meshes."""
    rng = np.random.default_rng(2024)
    box = dict(
        annulus_diameter=(19, 29), sinus_depth=(1.5, 6), sinus_height=(17, 25), stj_ratio=(0.85, 1.15),
        commissure_height=(11, 16), coaptation_height=(6, 10), leaflet_thickness=(0.6, 1.4),
        leaflet_billow=(2.0, 3.5), wall_thickness=(1.5, 3), lv_diameter=(32, 46), lv_length=(22, 35),
        lv_wall_thickness=(8, 12), lv_tilt=(0, 25),
    )
    built = 0
    while built < 8:
        values = {k: float(rng.uniform(*v)) for k, v in box.items()}
        try:
            params = TemplateParams.create(**values)
        except ConfigError:
            continue
        report = quality_report(build_template(params))
        assert report["all"]["inverted"] == 0, values
        built += 1


@pytest.mark.parametrize(
    "values, words",
    [
        ({"annulus_diameter": 45.0}, ["annulus_diameter", "45.0", "18.0", "32.0", "mm"]),
        ({"leaflet_thickness": -1}, ["leaflet_thickness", "0.4"]),
        ({"variant": "quadricuspid"}, ["variant", "tricuspid"]),
        ({"commissure_height": 20.0, "sinus_height": 18.0}, ["commissure_height", "sinus_height"]),
        ({"lv_length": 12.0, "lv_diameter": 60.0}, ["LV too short"]),
        ({"sinus_height": 13.6, "sinus_depth": 4.4, "wall_thickness": 2.4, "commissure_height": 10.0, "coaptation_height": 6.0}, ["sinuses too deep"]),
        ({"sinus_dpth": 3.0}, ["sinus_dpth", "not a known parameter"]),
    ],
)
def test_bad_parameters_are_named(values, words):
    with pytest.raises(ConfigError) as info:
        TemplateParams.create(**values)
    message = str(info.value)
    assert "\n" not in message
    for w in words:
        assert w in message


def test_params_from_yaml(tmp_path):
    path = tmp_path / "p.yaml"
    path.write_text("annulus_diameter: 25\nvariant: bicuspid\n")
    p = TemplateParams.from_file(path, resolution="coarse")
    assert (p.annulus_diameter, p.variant, p.resolution) == (25.0, "bicuspid", "coarse")
    path.write_text("- not a mapping\n")
    with pytest.raises(ConfigError, match="mapping"):
        TemplateParams.from_file(path)
    with pytest.raises(ConfigError, match="does not exist"):
        TemplateParams.from_file(tmp_path / "missing.yaml")
