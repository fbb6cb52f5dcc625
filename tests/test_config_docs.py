"""Configs carry provenance; the documentation lists every template parameter."""

from pathlib import Path

from snaptune.config import provenance, versions
from snaptune.template import TemplateParams

ROOT = Path(__file__).resolve().parents[1]


def test_provenance_records_config_and_versions():
    record = provenance(TemplateParams(annulus_diameter=24.0), seed=11, command="template")
    assert record["config"]["annulus_diameter"] == 24.0 and record["config_type"] == "TemplateParams"
    assert record["seed"] == 11
    v = versions()
    assert {"snaptune", "torch", "numpy", "python"} <= set(v)


def test_every_template_parameter_is_documented():
    text = (ROOT / "docs" / "template.md").read_text()
    for name in TemplateParams.model_fields:
        assert f"`{name}`" in text, name


def test_readme_opens_with_the_two_commands():
    head = "\n".join((ROOT / "README.md").read_text().splitlines()[:10])
    assert "make demo" in head and "make test" in head
