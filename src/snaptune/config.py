"""Typed configuration helpers shared by every stage.

Every stage's parameters are a pydantic model deriving from :class:`StageConfig`. Configs
load from YAML or JSON, report invalid values as one readable line naming the parameter and
its allowed range, and are stored next to every output together with the software versions
(:func:`provenance`) so that a result can be reproduced.
"""

from __future__ import annotations

import json
import platform
import sys
from pathlib import Path
from typing import Any, TypeVar

import yaml
from pydantic import BaseModel, ConfigDict, ValidationError

T = TypeVar("T", bound="StageConfig")


class ConfigError(ValueError):
    """A configuration value is missing, of the wrong type or out of its allowed range."""


class StageConfig(BaseModel):
    """Base class: unknown keys are rejected, values are validated on assignment."""

    model_config = ConfigDict(extra="forbid", validate_assignment=True, frozen=False)

    @classmethod
    def create(cls: type[T], **values: Any) -> T:
        """Build and validate; raises :class:`ConfigError` with a one-line message."""
        try:
            return cls(**values)
        except ValidationError as err:
            raise ConfigError(describe_validation_error(cls, err)) from None

    @classmethod
    def from_file(cls: type[T], path: str | Path, **overrides: Any) -> T:
        """Load a YAML or JSON file (missing keys take their defaults), then apply overrides."""
        path = Path(path)
        if not path.is_file():
            raise ConfigError(f"config file {path} does not exist")
        try:
            data = yaml.safe_load(path.read_text()) or {}
        except yaml.YAMLError as err:
            raise ConfigError(f"config file {path} is not valid YAML/JSON: {err}".splitlines()[0]) from None
        if not isinstance(data, dict):
            raise ConfigError(f"config file {path} must hold a mapping of parameter names to values")
        data.update({k: v for k, v in overrides.items() if v is not None})
        return cls.create(**data)


def describe_validation_error(model: type[BaseModel], err: ValidationError) -> str:
    """Turn the first pydantic error into 'parameter X = V: problem (allowed range a–b unit)'."""
    first = err.errors()[0]
    name = ".".join(str(p) for p in first["loc"]) or "(config)"
    field = model.model_fields.get(str(first["loc"][0])) if first["loc"] else None
    text = f"{model.__name__} parameter '{name}'"
    if first["type"] == "extra_forbidden":
        return f"{text} is not a known parameter; known: {', '.join(model.model_fields)}"
    if "input" in first and first["type"] != "missing":
        text += f" = {first['input']!r}"
    text += f": {first['msg']}"
    if field is not None:
        lo = hi = None
        for m in field.metadata:
            lo = getattr(m, "ge", lo) if getattr(m, "ge", None) is not None else lo
            hi = getattr(m, "le", hi) if getattr(m, "le", None) is not None else hi
        unit = (field.json_schema_extra or {}).get("unit", "") if isinstance(field.json_schema_extra, dict) else ""
        if lo is not None and hi is not None:
            text += f" (allowed range {lo}–{hi}{' ' + unit if unit else ''})"
    return text


def versions() -> dict[str, str]:
    """Versions of snaptune, Python and the numerical libraries in use."""
    from . import __version__

    out = {"snaptune": __version__, "python": sys.version.split()[0], "platform": platform.platform()}
    for mod in ("numpy", "torch", "scipy", "meshio", "pydantic"):
        try:
            out[mod] = __import__(mod).__version__
        except ImportError:  # pragma: no cover - all are hard dependencies
            continue
    return out


def provenance(config: BaseModel | None = None, **extra: Any) -> dict[str, Any]:
    """Everything needed to reproduce an output: versions, config, seed and extras."""
    record: dict[str, Any] = {"versions": versions()}
    if config is not None:
        record["config_type"] = type(config).__name__
        record["config"] = json.loads(config.model_dump_json())
    record.update(extra)
    return record
