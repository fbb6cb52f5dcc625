"""The command line: a thin layer over the API, with one-line errors and no partial files."""

import json

import pytest
from typer.testing import CliRunner

from snaptune.cli import app
from snaptune.io import read_provenance, read_vtu

runner = CliRunner()


def _ok(args):
    result = runner.invoke(app, args)
    assert result.exit_code == 0, result.output
    return result


def test_template_quality_export(tmp_path):
    mesh = tmp_path / "t.vtu"
    out = _ok(["template", "--out", str(mesh), "--resolution", "coarse", "--variant", "bicuspid"]).output
    assert "0 inverted" in out
    m = read_vtu(mesh)
    assert m.component_names == ["aorta", "leaflet_1", "leaflet_2", "lv"]
    prov = read_provenance(mesh)
    assert prov["config"]["variant"] == "bicuspid" and "torch" in prov["versions"]
    report = json.loads(_ok(["quality", str(mesh), "--json"]).output)
    assert report["all"]["inverted"] == 0 and report["aorta"]["cells"] > 0
    assert "SJ mean" in _ok(["quality", str(mesh)]).output
    _ok(["export", str(mesh), "--format", "inp", "--out", str(tmp_path / "t.inp"), "--hex-element", "C3D8I"])
    assert "TYPE=C3D8I" in (tmp_path / "t.inp").read_text()
    _ok(["export", str(mesh), "--format", "obj", "--out", str(tmp_path / "obj")])
    assert len(list((tmp_path / "obj").glob("*.obj"))) == 4


def test_template_from_config_file(tmp_path):
    cfg = tmp_path / "p.yaml"
    cfg.write_text("annulus_diameter: 26\nresolution: coarse\n")
    _ok(["template", "--out", str(tmp_path / "t.vtu"), "--config", str(cfg)])
    assert read_provenance(tmp_path / "t.vtu")["config"]["annulus_diameter"] == 26.0


@pytest.mark.parametrize(
    "args, words",
    [
        (["template", "--out", "{d}/t.vtu", "--resolution", "huge"], ["resolution"]),
        (["template", "--out", "{d}/t.stl"], [".vtu"]),
        (["quality", "{d}/missing.vtu"], ["does not exist"]),
        (["quality", "{d}/notamesh.vtu"], ["not a readable VTU mesh"]),
        (["export", "{d}/notamesh.vtu", "--format", "inp", "--out", "{d}/x.inp"], ["not a readable"]),
        (["render", "{d}/notamesh.vtu", "--out", "{d}/x.jpg"], [".png"]),
        (["simulate", "{d}/missing.vtu", "--out", "{d}/job"], ["does not exist"]),
        (["phantom", "--out", "{d}/ph", "--n", "0"], ["--n"]),
        (["phantom", "--out", "{d}/ph", "--n", "1", "--calcium", "lots"], ["calcium"]),
    ],
)
def test_errors_are_one_line_and_leave_nothing(tmp_path, args, words):
    (tmp_path / "notamesh.vtu").write_text("hello")
    before = set(tmp_path.iterdir())
    result = runner.invoke(app, [a.format(d=tmp_path) for a in args])
    assert result.exit_code == 2
    lines = [line for line in result.stderr.splitlines() if line.strip()]
    assert len(lines) == 1 and lines[0].startswith("error: ")
    for w in words:
        assert w in lines[0]
    assert set(tmp_path.iterdir()) == before


def test_unknown_export_format(tmp_path):
    mesh = tmp_path / "t.vtu"
    _ok(["template", "--out", str(mesh), "--resolution", "coarse"])
    result = runner.invoke(app, ["export", str(mesh), "--format", "step", "--out", str(tmp_path / "x.step")])
    assert result.exit_code == 2 and "unknown export format" in result.stderr
    assert not (tmp_path / "x.step").exists()


def test_version():
    assert "snaptune" in _ok(["--version"]).output


def test_every_documented_command_exists():
    import re
    from pathlib import Path

    readme = (Path(__file__).resolve().parents[1] / "README.md").read_text()
    code = "\n".join(re.findall(r"```bash\n(.*?)```", readme, flags=re.S))
    documented = set(re.findall(r"^snaptune (\w+)", code, flags=re.M))
    assert documented >= {"template", "quality", "export", "simulate", "render", "phantom", "train", "mesh"}
    for command in documented:
        assert runner.invoke(app, [command, "--help"]).exit_code == 0, command
